//! The blueprint decoder on arbitrary bytes, and the planner on whatever small blueprint decodes.
#![no_main]

use flotilla_planning::{Blueprint, Planner, SiteId};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    if let Ok(blueprint) = Blueprint::from_bytes(bytes) {
        if !blueprint.sites().is_empty() && blueprint.sites().len() <= 16 {
            let _ = Planner::new(&blueprint).plan(SiteId(0));
        }
    }
});
