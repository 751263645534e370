//! The blueprint decoder on hostile input: arbitrary bytes give a blueprint or an error, never a
//! panic, and whatever decodes can be planned without panicking.

use flotilla_planning::{Blueprint, Planner, SiteId};
use proptest::prelude::*;

/// Bytes biased toward the blueprint alphabet, so the parser gets past its first checks.
fn blueprint_like() -> impl Strategy<Value = Vec<u8>> {
    let byte = prop_oneof![
        4 => prop::sample::select(&b"[]# \n\r"[..]),
        1 => any::<u8>(),
    ];
    prop::collection::vec(byte, 0..160)
}

/// Every file of the fuzz corpus `blueprint` (run-time checkout, not build-time).
fn corpus() -> Vec<Vec<u8>> {
    let root = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
        || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
        std::path::PathBuf::from,
    );
    let dir = root.join("../../fuzz/corpus/blueprint");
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
        .filter(|bytes| Blueprint::from_bytes(bytes).is_ok())
        .count();
    assert!(decoded > 0, "the corpus holds valid blueprints too");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic_the_blueprint_decoder(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let _ = Blueprint::from_bytes(&bytes);
    }

    #[test]
    fn whatever_decodes_from_blueprint_like_bytes_plans_without_panicking(bytes in blueprint_like()) {
        if let Ok(blueprint) = Blueprint::from_bytes(&bytes) {
            if !blueprint.sites().is_empty() && blueprint.sites().len() <= 16 {
                let _ = Planner::new(&blueprint).plan(SiteId(0));
            }
        }
    }
}
