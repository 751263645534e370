//! The control socket's request parser on arbitrary request lines.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    let _ = flotilla_control_plane::protocol::parse_request(bytes);
});
