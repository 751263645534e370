//! The gateway's wire frame decoder on arbitrary bytes from the network.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    let _ = flotilla_gateway::Frame::decode(bytes);
});
