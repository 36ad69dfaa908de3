//! Matrix Market coordinate files (`.mtx`), the exchange format of FE codes and of the
//! SuiteSparse collection.
//!
//! Accepted: `%%MatrixMarket matrix coordinate real|integer general|symmetric`, then `%`
//! comment lines, a size line `rows cols entries`, and `entries` lines `i j value` with
//! 1-based indices (Boisvert, Pozo, Remington, *The Matrix Market Exchange Formats: Initial
//! Design*, NIST IR 5935, 1996). A symmetric file lists each off-diagonal entry once, in either
//! triangle; the reader mirrors it. Repeated entries at one position are summed (as an FE
//! assembly writes them). Anything else — `array` storage, `complex` or `pattern` fields,
//! `skew-symmetric` or `hermitian` symmetry, an index out of range, a count that does not
//! match, a value that is not a finite number — is an error that names the file and line.

use faer::sparse::{SparseColMat, Triplet};
use std::collections::HashMap;
use std::path::Path;

/// A square sparse matrix as read, with both triangles stored.
#[derive(Debug, Clone)]
pub struct MtxMatrix {
    /// The matrix, full storage (both triangles), duplicates summed.
    pub matrix: SparseColMat<usize, f64>,
    /// True when the header declared `symmetric`.
    pub declared_symmetric: bool,
}

/// Largest matrix dimension accepted: the DOF count of the largest FE model the sparse path is
/// meant for (10⁶–10⁷), with margin; it bounds the allocations made from the size line before
/// any entry is read.
pub const MAX_MTX_DIM: usize = 50_000_000;

/// Why a `.mtx` file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MtxError {
    /// The file could not be read.
    #[error("cannot read Matrix Market file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: crate::limits::ReadError,
    },
    /// The text is not a Matrix Market coordinate file of the accepted kinds.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong, with the line (1-based), as [`parse_mtx`] states it.
        message: String,
    },
}

/// Reads a `.mtx` file (see the module documentation).
pub fn read_mtx(path: &Path) -> Result<MtxMatrix, MtxError> {
    let text =
        crate::limits::read_bounded(path, crate::limits::max_input_bytes()).map_err(|source| {
            MtxError::Read {
                path: path.display().to_string(),
                source,
            }
        })?;
    parse_mtx(&text).map_err(|message| MtxError::Format {
        path: path.display().to_string(),
        message,
    })
}

/// Parses the text of a `.mtx` file; errors name the line (1-based).
pub fn parse_mtx(text: &str) -> Result<MtxMatrix, String> {
    let mut lines = text.lines().enumerate();
    let (_, header) = lines
        .next()
        .ok_or_else(|| "the file is empty (a Matrix Market header is expected)".to_string())?;
    let words: Vec<String> = header
        .split_whitespace()
        .map(|w| w.to_ascii_lowercase())
        .collect();
    if words.first().map(String::as_str) != Some("%%matrixmarket") || words.len() != 5 {
        return Err(format!(
            "line 1: `{header}` is not a Matrix Market header; expected `%%MatrixMarket matrix \
             coordinate real general` (or `symmetric`)"
        ));
    }
    if words[1] != "matrix" {
        return Err(format!(
            "line 1: object `{}` is not supported; only `matrix`",
            words[1]
        ));
    }
    if words[2] != "coordinate" {
        return Err(format!(
            "line 1: format `{}` is not supported; only `coordinate` (sparse) storage",
            words[2]
        ));
    }
    if words[3] != "real" && words[3] != "integer" {
        return Err(format!(
            "line 1: field `{}` is not supported; only `real` (or `integer`) values",
            words[3]
        ));
    }
    let symmetric = match words[4].as_str() {
        "general" => false,
        "symmetric" => true,
        other => {
            return Err(format!(
                "line 1: symmetry `{other}` is not supported; only `general` or `symmetric`"
            ))
        }
    };
    // Size line: the first line that is neither a comment nor blank.
    let (size_ln, size_line) = lines
        .by_ref()
        .find(|(_, l)| !(l.trim().is_empty() || l.trim_start().starts_with('%')))
        .ok_or_else(|| "no size line `rows cols entries` after the header".to_string())?;
    let dims: Vec<usize> = size_line
        .split_whitespace()
        .map(|t| t.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            format!(
                "line {}: `{size_line}` is not a size line `rows cols entries`",
                size_ln + 1
            )
        })?;
    let [rows, cols, nnz] = dims[..] else {
        return Err(format!(
            "line {}: `{size_line}` is not a size line `rows cols entries` (three integers)",
            size_ln + 1
        ));
    };
    if rows != cols {
        return Err(format!(
            "line {}: the matrix is {rows}×{cols}, but it must be square",
            size_ln + 1
        ));
    }
    if rows == 0 {
        return Err(format!("line {}: the matrix has no rows", size_ln + 1));
    }
    if rows > MAX_MTX_DIM {
        return Err(format!(
            "line {}: {rows} rows is above the limit of {MAX_MTX_DIM}",
            size_ln + 1
        ));
    }
    let n = rows;
    // Entries: sum repeats at one position; in a symmetric file, a pair given in both
    // triangles must agree.
    let mut entries: HashMap<(usize, usize), (f64, bool)> =
        HashMap::with_capacity(nnz.min(1 << 24));
    let mut count = 0usize;
    for (ln, line) in lines {
        let t = line.trim();
        if t.is_empty() || t.starts_with('%') {
            continue;
        }
        count += 1;
        if count > nnz {
            return Err(format!(
                "line {}: more entries than the {nnz} that the size line declares",
                ln + 1
            ));
        }
        let toks: Vec<&str> = t.split_whitespace().collect();
        if toks.len() != 3 {
            return Err(format!(
                "line {}: `{t}` is not an entry `row column value`",
                ln + 1
            ));
        }
        let idx = |s: &str, what: &str| -> Result<usize, String> {
            let v: usize = s
                .parse()
                .map_err(|_| format!("line {}: {what} `{s}` is not a positive integer", ln + 1))?;
            if v == 0 || v > n {
                return Err(format!(
                    "line {}: {what} index {v} is out of range 1..={n} (indices are 1-based)",
                    ln + 1
                ));
            }
            Ok(v - 1)
        };
        let i = idx(toks[0], "row")?;
        let j = idx(toks[1], "column")?;
        let v: f64 = toks[2]
            .parse()
            .map_err(|_| format!("line {}: value `{}` is not a number", ln + 1, toks[2]))?;
        if !v.is_finite() {
            return Err(format!("line {}: value {v} is not finite", ln + 1));
        }
        if symmetric && i != j {
            let key = (i.max(j), i.min(j));
            let lower = i > j;
            match entries.get_mut(&key) {
                Some((w, was_lower)) if *was_lower == lower => *w += v,
                Some((w, _)) => {
                    let scale = w.abs().max(v.abs());
                    if (*w - v).abs() > crate::structure::system::SYMMETRY_TOLERANCE * scale {
                        return Err(format!(
                            "line {}: the matrix is declared symmetric, but entry ({}, {}) = \
                             {v:e} differs from ({}, {}) = {w:e}",
                            ln + 1,
                            i + 1,
                            j + 1,
                            j + 1,
                            i + 1
                        ));
                    }
                }
                None => {
                    entries.insert(key, (v, lower));
                }
            }
        } else {
            entries.entry((i, j)).or_insert((0.0, true)).0 += v;
        }
    }
    if count != nnz {
        return Err(format!(
            "the size line declares {nnz} entries but the file has {count}"
        ));
    }
    let mut triplets = Vec::with_capacity(if symmetric { 2 } else { 1 } * entries.len());
    for (&(i, j), &(v, _)) in &entries {
        triplets.push(Triplet::new(i, j, v));
        if symmetric && i != j {
            triplets.push(Triplet::new(j, i, v));
        }
    }
    let matrix = SparseColMat::try_new_from_triplets(n, n, &triplets)
        .map_err(|e| format!("cannot build the sparse matrix: {e:?}"))?;
    Ok(MtxMatrix {
        matrix,
        declared_symmetric: symmetric,
    })
}

/// Writes `a` as a symmetric Matrix Market file (lower triangle), values in shortest
/// round-trip form so that reading it back gives the same f64s.
pub fn write_mtx_symmetric(
    path: &Path,
    a: &SparseColMat<usize, f64>,
    comment: &str,
) -> std::io::Result<()> {
    use std::io::Write;
    let mut lower = 0usize;
    for j in 0..a.ncols() {
        lower += a.row_idx_of_col_raw(j).iter().filter(|&&i| i >= j).count();
    }
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "%%MatrixMarket matrix coordinate real symmetric")?;
    for line in comment.lines() {
        writeln!(w, "% {line}")?;
    }
    writeln!(w, "{} {} {lower}", a.nrows(), a.ncols())?;
    for j in 0..a.ncols() {
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j).iter()) {
            if i >= j {
                writeln!(w, "{} {} {v:?}", i + 1, j + 1)?;
            }
        }
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dense(m: &MtxMatrix) -> Vec<Vec<f64>> {
        let d = m.matrix.to_dense();
        (0..d.nrows())
            .map(|i| (0..d.ncols()).map(|j| d[(i, j)]).collect())
            .collect()
    }

    /// A symmetric file lists one triangle; the reader mirrors it and sums repeats.
    #[test]
    fn reads_symmetric_and_general() {
        let s = "%%MatrixMarket matrix coordinate real symmetric\n% c\n3 3 4\n1 1 2\n2 1 -1\n2 1 \
                 -0.5\n3 3 4e0\n";
        let m = parse_mtx(s).unwrap();
        assert!(m.declared_symmetric);
        assert_eq!(
            dense(&m),
            vec![
                vec![2.0, -1.5, 0.0],
                vec![-1.5, 0.0, 0.0],
                vec![0.0, 0.0, 4.0]
            ]
        );
        let g = "%%MatrixMarket matrix coordinate integer general\n2 2 2\n1 2 3\n2 1 5\n";
        let m = parse_mtx(g).unwrap();
        assert!(!m.declared_symmetric);
        assert_eq!(dense(&m), vec![vec![0.0, 3.0], vec![5.0, 0.0]]);
    }

    #[test]
    fn rejects_bad_files() {
        let cases = [
            (
                "%%MatrixMarket matrix array real general\n2 2\n1\n2\n3\n4\n",
                "only `coordinate`",
            ),
            (
                "%%MatrixMarket matrix coordinate complex general\n1 1 1\n1 1 1 0\n",
                "only `real`",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 1\n3 1 1\n",
                "row index 3 is out of range 1..=2",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 1\n1 0 1\n",
                "column index 0 is out of range",
            ),
            (
                "%%MatrixMarket matrix coordinate real symmetric\n2 2 2\n2 1 1\n1 2 2\n",
                "declared symmetric",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 3 0\n",
                "must be square",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1\n",
                "declares 2 entries but the file has 1",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 nan\n",
                "not finite",
            ),
            ("1 1 1\n1 1 1\n", "not a Matrix Market header"),
        ];
        for (text, want) in cases {
            let e = parse_mtx(text).unwrap_err();
            assert!(e.contains(want), "{e} does not contain {want}");
        }
    }

    /// Writing and reading back gives the same matrix, bit for bit.
    #[test]
    fn round_trip() {
        let t = [
            Triplet::new(0usize, 0usize, 1.0 / 3.0),
            Triplet::new(1, 0, -0.1),
            Triplet::new(0, 1, -0.1),
            Triplet::new(1, 1, 2.0e-7),
        ];
        let a = SparseColMat::try_new_from_triplets(2, 2, &t).unwrap();
        let dir = std::env::temp_dir().join(format!("railvib-mtx-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.mtx");
        write_mtx_symmetric(&p, &a, "test").unwrap();
        let b = read_mtx(&p).unwrap();
        assert_eq!(a.to_dense(), b.matrix.to_dense());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
