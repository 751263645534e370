//! The gateway's frame decoder on hostile input from the network: arbitrary bytes give a frame
//! or an error, never a panic, and every frame survives a round trip.

use flotilla_gateway::frame::{Frame, FRAME_VERSION};
use proptest::prelude::*;

/// Every file of the fuzz corpus `frame` (run-time checkout, not build-time).
fn corpus() -> Vec<Vec<u8>> {
    let root = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
        || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
        std::path::PathBuf::from,
    );
    let dir = root.join("../../fuzz/corpus/frame");
    let files: Vec<Vec<u8>> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| std::fs::read(entry.expect("entry").path()).expect("corpus file"))
        .collect();
    assert!(!files.is_empty(), "{} is empty", dir.display());
    files
}

#[test]
fn the_fuzz_corpus_replays_without_panic() {
    let decoded = corpus()
        .iter()
        .filter(|bytes| Frame::decode(bytes).is_ok())
        .count();
    assert!(decoded > 0, "the corpus holds valid frames too");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic_the_frame_decoder(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let _ = Frame::decode(&bytes);
    }

    #[test]
    fn a_valid_frame_with_bytes_flipped_or_cut_never_panics(
        origin in "[a-z0-9-]{0,24}",
        seq in any::<u64>(),
        payload in prop::collection::vec(any::<u8>(), 0..64),
        flip in any::<(usize, u8)>(),
        cut in any::<usize>(),
    ) {
        let frame = Frame { version: FRAME_VERSION, origin_host: origin, seq, payload };
        let mut bytes = frame.encode().expect("encodes");
        prop_assert_eq!(Frame::decode(&bytes).expect("round trip"), frame);
        let at = flip.0 % bytes.len();
        bytes[at] ^= flip.1;
        let _ = Frame::decode(&bytes);
        let _ = Frame::decode(&bytes[..cut % (bytes.len() + 1)]);
    }
}
