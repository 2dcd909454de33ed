//! The vehicle file loader: `hsv_dynamics::vehicle::Vehicle::from_embedded_tables`
//! on arbitrary vehicle.toml text (the table files are the embedded
//! winged-cone CSVs), then one aero and propulsion evaluation.
#![no_main]

use hsv_dynamics::vehicle::{OutOfRangeLog, Vehicle};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(text) = hsv_fuzz::text(data) else {
        return;
    };
    if let Ok(v) = Vehicle::from_embedded_tables(text, "fuzz/vehicle.toml") {
        let mut log = OutOfRangeLog::new();
        let _ = v.aero(3.5, 0.05, 0.1, &mut log);
        let _ = v.propulsion(1.0, 3.5, 1000.0, &mut log);
        let _ = v.mass_properties(200_000.0);
    }
});
