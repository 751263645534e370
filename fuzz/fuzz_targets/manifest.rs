//! The launch manifest parser (TOML, then every validation) on arbitrary text.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    if let Ok(text) = std::str::from_utf8(bytes) {
        let _ =
            flotilla_runtime::manifest::Manifest::parse(std::path::Path::new("fuzz.toml"), text);
    }
});
