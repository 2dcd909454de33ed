//! The CSV long-form table loader: `hsv_tables::TableSet::from_csv_str`,
//! then every accepted table built and evaluated.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(text) = hsv_fuzz::text(data) else {
        return;
    };
    if let Ok(set) = hsv_tables::TableSet::from_csv_str(text, "fuzz.csv") {
        hsv_fuzz::exercise_tables(&set);
    }
});
