//! The gateway's wire frame decoder on arbitrary bytes from the network (its source included as
//! it is, so this target does not build the gateway's transports).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[allow(dead_code)] // the decoder is what is fuzzed, not the rest of the file
#[path = "../../actors/gateway/src/frame.rs"]
mod frame;

fuzz_target!(|bytes: &[u8]| {
    let _ = frame::Frame::decode(bytes);
});
