//! The `flotilla assign` cost-file reader, then both solvers, on arbitrary bytes; the first byte
//! picks n.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../deploy/src/commands/cost_file.rs"]
mod cost_file;

fuzz_target!(|bytes: &[u8]| {
    let Some((&n, matrix)) = bytes.split_first() else {
        return;
    };
    let n = usize::from(n % 9);
    if let Ok(values) = cost_file::decode_costs(matrix, n) {
        let costs = flotilla_planning::Costs {
            values: &values,
            rows: n,
            cols: n,
        };
        let _ = flotilla_planning::solve_sum(costs);
        let _ = flotilla_planning::solve_bottleneck(costs);
    }
});
