//! The cost file of `flotilla assign`: n*n little-endian f64, row-major, every cost finite.
//! Depends on nothing but `thiserror`, so the fuzz targets include it as it is.

/// Why a cost file is not an n x n matrix of costs.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CostFileError {
    #[error("it has {bytes} bytes, but a {n} x {n} matrix of f64 needs {needed} bytes")]
    WrongSize {
        bytes: usize,
        n: usize,
        needed: String,
    },
    #[error("cost {index} (row {row}, column {col}) is {value}; costs must be finite")]
    NotFinite {
        index: usize,
        row: usize,
        col: usize,
        value: f64,
    },
}

/// The row-major costs in `bytes` (little-endian f64), checked for size and finiteness.
pub fn decode_costs(bytes: &[u8], n: usize) -> Result<Vec<f64>, CostFileError> {
    let expected = n.checked_mul(n).and_then(|v| v.checked_mul(8));
    if expected != Some(bytes.len()) {
        let needed = expected.map_or("more than addressable".to_string(), |b| b.to_string());
        return Err(CostFileError::WrongSize {
            bytes: bytes.len(),
            n,
            needed,
        });
    }
    let mut values = Vec::with_capacity(n * n);
    for (index, chunk) in bytes.chunks_exact(8).enumerate() {
        let mut word = [0; 8];
        word.copy_from_slice(chunk);
        let value = f64::from_le_bytes(word);
        if !value.is_finite() {
            return Err(CostFileError::NotFinite {
                index,
                row: index / n,
                col: index % n,
                value,
            });
        }
        values.push(value);
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;
    use flotilla_planning::{solve_bottleneck, solve_sum, Costs};

    fn encode(values: &[f64]) -> Vec<u8> {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    #[test]
    fn a_matrix_of_the_wrong_size_or_with_nan_is_an_error_naming_it() {
        assert!(matches!(
            decode_costs(&[0; 24], 2),
            Err(CostFileError::WrongSize { bytes: 24, .. })
        ));
        assert!(matches!(
            decode_costs(&[], usize::MAX),
            Err(CostFileError::WrongSize { .. })
        ));
        let error = decode_costs(&encode(&[1.0, 2.0, f64::NAN, 4.0]), 2).expect_err("nan");
        assert!(
            matches!(error, CostFileError::NotFinite { row: 1, col: 0, .. }),
            "{error}"
        );
        assert_eq!(
            decode_costs(&encode(&[1.0, 2.0, 3.0, 4.0]), 2),
            Ok(vec![1.0, 2.0, 3.0, 4.0])
        );
    }

    /// Every file of the fuzz corpus `cost_file` (run-time checkout, not build-time).
    fn corpus() -> Vec<Vec<u8>> {
        let root = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        );
        let dir = root.join("../fuzz/corpus/cost_file");
        let files: Vec<Vec<u8>> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|entry| std::fs::read(entry.expect("entry").path()).expect("corpus file"))
            .collect();
        assert!(!files.is_empty(), "{} is empty", dir.display());
        files
    }

    #[test]
    fn the_fuzz_corpus_replays_without_panic() {
        for bytes in corpus() {
            let Some((&n, matrix)) = bytes.split_first() else {
                continue;
            };
            let n = usize::from(n % 9);
            if let Ok(values) = decode_costs(matrix, n) {
                let costs = Costs {
                    values: &values,
                    rows: n,
                    cols: n,
                };
                let _ = solve_sum(costs);
                let _ = solve_bottleneck(costs);
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_cost_files_never_panic_the_reader_or_the_solvers(
            bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..300),
            n in 0usize..7,
        ) {
            if let Ok(values) = decode_costs(&bytes, n) {
                let costs = Costs { values: &values, rows: n, cols: n };
                let _ = solve_sum(costs);
                let _ = solve_bottleneck(costs);
            }
        }

        #[test]
        fn finite_matrices_of_any_magnitude_never_panic_the_solvers(
            values in proptest::collection::vec(proptest::num::f64::NORMAL | proptest::num::f64::ZERO, 16),
        ) {
            let bytes = encode(&values);
            let values = decode_costs(&bytes, 4).expect("finite");
            let costs = Costs { values: &values, rows: 4, cols: 4 };
            let _ = solve_sum(costs);
            let _ = solve_bottleneck(costs);
        }
    }
}
