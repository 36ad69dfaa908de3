//! Matrix Market coordinate files (`.mtx`), the exchange format of FE codes and of the
//! SuiteSparse collection.
//!
//! Accepted: `%%MatrixMarket matrix coordinate real|integer general|symmetric`, then `%`
//! comment lines, a size line `rows cols entries`, and `entries` lines `i j value` with
//! 1-based indices (Boisvert, Pozo, Remington, *The Matrix Market Exchange Formats: Initial
//! Design*, NIST IR 5935, 1996). A symmetric file lists each off-diagonal entry once, in either
//! triangle; the reader mirrors it.
//!
//! Repeated entries. The format lists the nonzeros of a matrix, one line each; it says
//! nothing of a position given twice. Two readings are in use, and railvib takes each where
//! it is the only safe one:
//! - `general`: repeats at one position are *summed*, as an FE code writes unassembled element
//!   contributions and as the readers of MATLAB and SciPy (a COO matrix) combine them.
//! - `symmetric`: the file stores one triangle, so each position has one entry; a position
//!   given twice in the same triangle (or a diagonal entry given twice) is an *error* naming the
//!   file, the entry and both lines, since a symmetric file with a repeat is most often two
//!   files or two triangles concatenated, and summing it would double a stiffness silently. A
//!   pair given once in each triangle is the same entry stated twice and must agree.
//!
//! Anything else — `array` storage, `complex` or `pattern` fields,
//! `skew-symmetric` or `hermitian` symmetry, an index out of range, a count that does not
//! match, a value that is not a finite number — is an error that names the file and line.

use faer::sparse::{SparseColMat, Triplet};
use std::collections::HashMap;
use std::path::Path;

/// A square sparse matrix as read, with both triangles stored.
#[derive(Debug, Clone)]
pub struct MtxMatrix {
    /// The matrix, full storage (both triangles); repeats of a `general` file summed.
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
    #[error("{path}: {problem}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong, with the line (1-based), as [`parse_mtx`] finds it.
        problem: MtxProblem,
    },
}

/// Which index of an entry `row column value`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MtxIndex {
    /// The first, the row.
    Row,
    /// The second, the column.
    Column,
}

impl std::fmt::Display for MtxIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MtxIndex::Row => "row",
            MtxIndex::Column => "column",
        })
    }
}

/// What is wrong with the text of a `.mtx` file; `line` fields are 1-based line numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MtxProblem {
    /// No text at all.
    #[error("the file is empty (a Matrix Market header is expected)")]
    Empty,
    /// A first line that is not `%%MatrixMarket` and four words.
    #[error(
        "line 1: `{header}` is not a Matrix Market header; expected `%%MatrixMarket matrix \
         coordinate real general` (or `symmetric`)"
    )]
    NotHeader {
        /// The first line as read.
        header: String,
    },
    /// A header word outside the accepted kinds.
    #[error("line 1: {part} `{given}` is not supported; only {allowed}")]
    Unsupported {
        /// Which word of the header (`object`, `format`, `field`, `symmetry`).
        part: &'static str,
        /// The word as read (lower-cased).
        given: String,
        /// What is accepted there (``` `coordinate` (sparse) storage ```).
        allowed: &'static str,
    },
    /// Nothing but comments and blank lines after the header.
    #[error("no size line `rows cols entries` after the header")]
    NoSizeLine,
    /// A size line with a word that is not a non-negative integer.
    #[error("line {line}: `{text}` is not a size line `rows cols entries`")]
    BadSizeLine {
        /// The line.
        line: usize,
        /// The line's text.
        text: String,
    },
    /// A size line of integers, but not three of them.
    #[error("line {line}: `{text}` is not a size line `rows cols entries` (three integers)")]
    SizeLineCount {
        /// The line.
        line: usize,
        /// The line's text.
        text: String,
        /// Integers on it (3 expected).
        count: usize,
    },
    /// Rows ≠ columns.
    #[error("line {line}: the matrix is {rows}×{cols}, but it must be square")]
    NotSquare {
        /// The size line.
        line: usize,
        /// Rows declared.
        rows: usize,
        /// Columns declared.
        cols: usize,
    },
    /// A 0×0 matrix.
    #[error("line {line}: the matrix has no rows")]
    NoRows {
        /// The size line.
        line: usize,
    },
    /// More rows than [`MAX_MTX_DIM`].
    #[error("line {line}: {rows} rows is above the limit of {max}")]
    TooLarge {
        /// The size line.
        line: usize,
        /// Rows declared.
        rows: usize,
        /// The limit ([`MAX_MTX_DIM`]).
        max: usize,
    },
    /// An entry past the count of the size line.
    #[error("line {line}: more entries than the {declared} that the size line declares")]
    TooManyEntries {
        /// The first entry past the count.
        line: usize,
        /// Entries the size line declares.
        declared: usize,
    },
    /// A line that is not three words.
    #[error("line {line}: `{text}` is not an entry `row column value`")]
    NotEntry {
        /// The line.
        line: usize,
        /// The line's text, trimmed.
        text: String,
    },
    /// An index that is not a non-negative integer.
    #[error("line {line}: {index} `{text}` is not a positive integer")]
    BadIndex {
        /// The line.
        line: usize,
        /// Which index.
        index: MtxIndex,
        /// The index as written.
        text: String,
    },
    /// An index outside `1..=size`.
    #[error("line {line}: {index} index {value} is out of range 1..={size} (indices are 1-based)")]
    IndexOutOfRange {
        /// The line.
        line: usize,
        /// Which index.
        index: MtxIndex,
        /// The index given (1-based).
        value: usize,
        /// The matrix dimension, the largest index allowed.
        size: usize,
    },
    /// A value that does not parse as a number.
    #[error("line {line}: value `{text}` is not a number")]
    NotANumber {
        /// The line.
        line: usize,
        /// The value as written.
        text: String,
    },
    /// A value that parses to ±∞ or NaN.
    #[error("line {line}: value {value} is not finite", value = crate::limits::Sig(*value))]
    NotFinite {
        /// The line.
        line: usize,
        /// The value read.
        value: f64,
    },
    /// In a file declared symmetric, an entry that differs from its mirror beyond
    /// [`crate::structure::system::SYMMETRY_TOLERANCE`] (relative).
    #[error("line {line}: the matrix is declared symmetric, but entry ({row}, {col}) = {value} \
         differs from ({col}, {row}) = {mirror}", value = crate::limits::Sig(*value), mirror = crate::limits::Sig(*mirror))]
    Asymmetric {
        /// The line of the entry.
        line: usize,
        /// Its row (1-based).
        row: usize,
        /// Its column (1-based).
        col: usize,
        /// Its value.
        value: f64,
        /// The value given at the mirrored position (summed, if repeated).
        mirror: f64,
    },
    /// In a file declared symmetric, a position given twice in the same triangle.
    #[error(
        "line {line}: the matrix is declared symmetric, but entry ({row}, {col}) is given again \
         (first on line {first_line}): a symmetric file lists each entry of one triangle once"
    )]
    Repeated {
        /// The line of the repeat.
        line: usize,
        /// Its row (1-based).
        row: usize,
        /// Its column (1-based).
        col: usize,
        /// The line where the position was first given.
        first_line: usize,
    },
    /// Fewer entries than the size line declares.
    #[error("the size line declares {declared} entries but the file has {found}")]
    EntryCount {
        /// Entries the size line declares.
        declared: usize,
        /// Entries in the file.
        found: usize,
    },
    /// The sparse matrix could not be built from the entries.
    #[error("cannot build the sparse matrix: {reason}")]
    Build {
        /// The sparse library's error, as its debug text.
        reason: String,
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
    parse_mtx(&text).map_err(|problem| MtxError::Format {
        path: path.display().to_string(),
        problem,
    })
}

/// Parses the text of a `.mtx` file; errors name the line (1-based).
pub fn parse_mtx(text: &str) -> Result<MtxMatrix, MtxProblem> {
    let mut lines = text.lines().enumerate();
    let (_, header) = lines.next().ok_or(MtxProblem::Empty)?;
    let words: Vec<String> = header
        .split_whitespace()
        .map(|w| w.to_ascii_lowercase())
        .collect();
    if words.first().map(String::as_str) != Some("%%matrixmarket") || words.len() != 5 {
        return Err(MtxProblem::NotHeader {
            header: header.into(),
        });
    }
    let unsupported = |part, given: &str, allowed| MtxProblem::Unsupported {
        part,
        given: given.into(),
        allowed,
    };
    if words[1] != "matrix" {
        return Err(unsupported("object", &words[1], "`matrix`"));
    }
    if words[2] != "coordinate" {
        return Err(unsupported(
            "format",
            &words[2],
            "`coordinate` (sparse) storage",
        ));
    }
    if words[3] != "real" && words[3] != "integer" {
        return Err(unsupported(
            "field",
            &words[3],
            "`real` (or `integer`) values",
        ));
    }
    let symmetric = match words[4].as_str() {
        "general" => false,
        "symmetric" => true,
        other => return Err(unsupported("symmetry", other, "`general` or `symmetric`")),
    };
    // Size line: the first line that is neither a comment nor blank.
    let (size_ln, size_line) = lines
        .by_ref()
        .find(|(_, l)| !(l.trim().is_empty() || l.trim_start().starts_with('%')))
        .ok_or(MtxProblem::NoSizeLine)?;
    let size_ln = size_ln + 1;
    let dims: Vec<usize> = size_line
        .split_whitespace()
        .map(|t| t.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| MtxProblem::BadSizeLine {
            line: size_ln,
            text: size_line.into(),
        })?;
    let [rows, cols, nnz] = dims[..] else {
        return Err(MtxProblem::SizeLineCount {
            line: size_ln,
            text: size_line.into(),
            count: dims.len(),
        });
    };
    if rows != cols {
        return Err(MtxProblem::NotSquare {
            line: size_ln,
            rows,
            cols,
        });
    }
    if rows == 0 {
        return Err(MtxProblem::NoRows { line: size_ln });
    }
    if rows > MAX_MTX_DIM {
        return Err(MtxProblem::TooLarge {
            line: size_ln,
            rows,
            max: MAX_MTX_DIM,
        });
    }
    let n = rows;
    // Entries: in a general file, sum repeats at one position; in a symmetric file, a repeat in
    // the same triangle is an error and a pair given in both triangles must agree. The value
    // keeps the entry, whether it was in the lower triangle, and its line.
    let mut entries: HashMap<(usize, usize), (f64, bool, usize)> =
        HashMap::with_capacity(nnz.min(1 << 24));
    let mut count = 0usize;
    for (ln, line) in lines {
        let ln = ln + 1;
        let t = line.trim();
        if t.is_empty() || t.starts_with('%') {
            continue;
        }
        count += 1;
        if count > nnz {
            return Err(MtxProblem::TooManyEntries {
                line: ln,
                declared: nnz,
            });
        }
        let toks: Vec<&str> = t.split_whitespace().collect();
        if toks.len() != 3 {
            return Err(MtxProblem::NotEntry {
                line: ln,
                text: t.into(),
            });
        }
        let idx = |s: &str, index: MtxIndex| -> Result<usize, MtxProblem> {
            let v: usize = s.parse().map_err(|_| MtxProblem::BadIndex {
                line: ln,
                index,
                text: s.into(),
            })?;
            if v == 0 || v > n {
                return Err(MtxProblem::IndexOutOfRange {
                    line: ln,
                    index,
                    value: v,
                    size: n,
                });
            }
            Ok(v - 1)
        };
        let i = idx(toks[0], MtxIndex::Row)?;
        let j = idx(toks[1], MtxIndex::Column)?;
        let v: f64 = toks[2].parse().map_err(|_| MtxProblem::NotANumber {
            line: ln,
            text: toks[2].into(),
        })?;
        if !v.is_finite() {
            return Err(MtxProblem::NotFinite { line: ln, value: v });
        }
        if symmetric {
            let key = (i.max(j), i.min(j));
            let lower = i > j;
            match entries.get_mut(&key) {
                Some((_, was_lower, first)) if *was_lower == lower || i == j => {
                    return Err(MtxProblem::Repeated {
                        line: ln,
                        row: i + 1,
                        col: j + 1,
                        first_line: *first,
                    })
                }
                Some((w, _, _)) => {
                    let scale = w.abs().max(v.abs());
                    if (*w - v).abs() > crate::structure::system::SYMMETRY_TOLERANCE * scale {
                        return Err(MtxProblem::Asymmetric {
                            line: ln,
                            row: i + 1,
                            col: j + 1,
                            value: v,
                            mirror: *w,
                        });
                    }
                }
                None => {
                    entries.insert(key, (v, lower, ln));
                }
            }
        } else {
            entries.entry((i, j)).or_insert((0.0, true, ln)).0 += v;
        }
    }
    if count != nnz {
        return Err(MtxProblem::EntryCount {
            declared: nnz,
            found: count,
        });
    }
    let mut triplets = Vec::with_capacity(if symmetric { 2 } else { 1 } * entries.len());
    for (&(i, j), &(v, _, _)) in &entries {
        triplets.push(Triplet::new(i, j, v));
        if symmetric && i != j {
            triplets.push(Triplet::new(j, i, v));
        }
    }
    let matrix =
        SparseColMat::try_new_from_triplets(n, n, &triplets).map_err(|e| MtxProblem::Build {
            reason: format!("{e:?}"),
        })?;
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

    /// A symmetric file lists one triangle; the reader mirrors it. A general file sums the
    /// repeats at one position.
    #[test]
    fn reads_symmetric_and_general() {
        let s = "%%MatrixMarket matrix coordinate real symmetric\n% c\n3 3 3\n1 1 2\n2 1 \
                 -1.5\n3 3 4e0\n";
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
        let g = "%%MatrixMarket matrix coordinate integer general\n2 2 3\n1 2 3\n2 1 5\n1 2 1\n";
        let m = parse_mtx(g).unwrap();
        assert!(!m.declared_symmetric);
        assert_eq!(dense(&m), vec![vec![0.0, 4.0], vec![5.0, 0.0]]);
    }

    /// A repeated entry of a symmetric file was summed: the lower entry (2, 1) twice, and a
    /// diagonal entry twice, are now errors naming the entry and both lines; the same pair in
    /// both triangles, agreeing, stays accepted.
    #[test]
    fn a_repeat_in_a_symmetric_file_is_an_error() {
        let head = "%%MatrixMarket matrix coordinate real symmetric\n2 2 3\n";
        let e = parse_mtx(&format!("{head}1 1 2\n2 1 -1\n2 1 -0.5\n")).unwrap_err();
        assert_eq!(
            e,
            MtxProblem::Repeated {
                line: 5,
                row: 2,
                col: 1,
                first_line: 4
            }
        );
        assert!(
            e.to_string()
                .contains("entry (2, 1) is given again (first on line 4)"),
            "{e}"
        );
        let e = parse_mtx(&format!("{head}1 1 2\n2 2 1\n1 1 2\n")).unwrap_err();
        assert!(
            matches!(
                e,
                MtxProblem::Repeated {
                    row: 1,
                    col: 1,
                    first_line: 3,
                    ..
                }
            ),
            "{e:?}"
        );
        let m = parse_mtx(&format!("{head}1 1 2\n2 1 -1\n1 2 -1\n")).unwrap();
        assert_eq!(dense(&m), vec![vec![2.0, -1.0], vec![-1.0, 0.0]]);
        // Through the reader, the error names the file.
        let p = std::env::temp_dir().join(format!("railvib-rep-{}.mtx", std::process::id()));
        std::fs::write(&p, format!("{head}1 1 2\n2 1 -1\n2 1 -0.5\n")).unwrap();
        let e = read_mtx(&p).unwrap_err().to_string();
        let _ = std::fs::remove_file(&p);
        assert!(e.starts_with(&format!("{}: line 5:", p.display())), "{e}");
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
            let e = parse_mtx(text).unwrap_err().to_string();
            assert!(e.contains(want), "{e} does not contain {want}");
        }
    }

    /// The typed problems carry the line and the numbers of the file.
    #[test]
    fn problems_carry_the_line_and_the_numbers() {
        // Row 3 on line 3 of a 2×2 matrix.
        assert_eq!(
            parse_mtx("%%MatrixMarket matrix coordinate real general\n2 2 1\n3 1 1\n").unwrap_err(),
            MtxProblem::IndexOutOfRange {
                line: 3,
                index: MtxIndex::Row,
                value: 3,
                size: 2
            }
        );
        // Entry (1, 2) = 2 on line 4 against (2, 1) = 1 on line 3.
        assert_eq!(
            parse_mtx("%%MatrixMarket matrix coordinate real symmetric\n2 2 2\n2 1 1\n1 2 2\n")
                .unwrap_err(),
            MtxProblem::Asymmetric {
                line: 4,
                row: 1,
                col: 2,
                value: 2.0,
                mirror: 1.0
            }
        );
        // The size line declares 2 entries; the file has 1.
        assert_eq!(
            parse_mtx("%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1\n").unwrap_err(),
            MtxProblem::EntryCount {
                declared: 2,
                found: 1
            }
        );
        // 2 rows and 3 columns on the size line, line 2.
        assert_eq!(
            parse_mtx("%%MatrixMarket matrix coordinate real general\n2 3 0\n").unwrap_err(),
            MtxProblem::NotSquare {
                line: 2,
                rows: 2,
                cols: 3
            }
        );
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
