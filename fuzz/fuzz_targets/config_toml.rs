//! The leg configuration loader: `hsv_cli::config::LegConfig::parse` on
//! arbitrary text (TOML syntax, `deny_unknown_fields`, range validation).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(text) = hsv_fuzz::text(data) else {
        return;
    };
    if let Ok(cfg) = hsv_cli::config::LegConfig::parse(text, "fuzz.toml") {
        let _ = cfg.initial_state_or_default();
    }
});
