//! The control socket's request parser on arbitrary request lines.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[allow(dead_code)] // the parser is what is fuzzed, not the replies
#[path = "../../runtime/control-plane/src/protocol.rs"]
mod protocol;

fuzz_target!(|bytes: &[u8]| {
    let _ = protocol::parse_request(bytes);
});
