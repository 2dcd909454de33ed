//! The TOML table loader: `hsv_tables::TableSet::from_toml_str`, then every
//! accepted table built and evaluated.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(text) = hsv_fuzz::text(data) else {
        return;
    };
    if let Ok(set) = hsv_tables::TableSet::from_toml_str(text, "fuzz.toml") {
        hsv_fuzz::exercise_tables(&set);
    }
});
