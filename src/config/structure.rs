//! The structure: `[system]` (the matrices, inline, in text files or in Matrix Market files,
//! and the damping) and the general-system job built on it.

use super::elements::system_job_rest;
use super::{ConfigError, ConfigProblem, FrcJob, MatrixFileError, SystemFile};
use crate::structure::system::{Damping, LinearSystem, ModalDamping, SystemError};
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::path::Path;

impl MatrixSpec {
    /// True for a path ending in `.mtx` (a Matrix Market file).
    pub fn is_mtx(&self) -> bool {
        matches!(self, MatrixSpec::File(p) if p.to_ascii_lowercase().ends_with(".mtx"))
    }
}

/// A matrix given inline (rows), as a path to a whitespace-separated text file, or as a path
/// to a Matrix Market coordinate file (`.mtx`, real, general or symmetric), which keeps the
/// structure sparse from the file to the solver.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MatrixSpec {
    /// The rows of the matrix, written inline in the file.
    Rows(Vec<Vec<f64>>),
    /// Path of a text or Matrix Market (`.mtx`) file, relative to the configuration file.
    File(String),
}

impl<'de> Deserialize<'de> for MatrixSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = toml::Value::deserialize(d)?;
        let expected =
            "expected an array of rows of numbers, such as [[1.0, 0.0], [0.0, 1.0]], or \
                        the path of a whitespace-separated text file";
        match v {
            toml::Value::String(s) => Ok(MatrixSpec::File(s)),
            toml::Value::Array(rows) => {
                let mut out = Vec::with_capacity(rows.len());
                for (i, row) in rows.iter().enumerate() {
                    let toml::Value::Array(row) = row else {
                        return Err(D::Error::custom(format!(
                            "row {i} is not an array; {expected}"
                        )));
                    };
                    let mut r = Vec::with_capacity(row.len());
                    for (j, x) in row.iter().enumerate() {
                        r.push(match x {
                            toml::Value::Float(f) => *f,
                            toml::Value::Integer(k) => *k as f64,
                            _ => {
                                return Err(D::Error::custom(format!(
                                    "entry ({i},{j}) is not a number; {expected}"
                                )))
                            }
                        });
                    }
                    out.push(r);
                }
                Ok(MatrixSpec::Rows(out))
            }
            _ => Err(D::Error::custom(expected)),
        }
    }
}

/// One damping ratio for all modes, or one per mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RatioSpec {
    /// One modal damping ratio ξ for every mode (dimensionless, 0 ≤ ξ < 1).
    Uniform(f64),
    /// One modal damping ratio ξ_j per mode, lowest mode first (dimensionless, each 0 ≤ ξ_j < 1).
    PerMode(Vec<f64>),
}

/// `[system]`: the linear structure as matrices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSection {
    /// Mass matrix M (kg, or the file's consistent units); symmetric positive definite.
    pub mass: MatrixSpec,
    /// Stiffness matrix K (N/m, or the file's consistent units); symmetric.
    pub stiffness: MatrixSpec,
    /// Viscous damping matrix C (N·s/m); exclusive with `modal_damping`.
    pub damping: Option<MatrixSpec>,
    /// Modal damping ratios ξ_j, which set ΦᵀCΦ = diag(2 ξ_j ω_j); exclusive with `damping`.
    pub modal_damping: Option<RatioSpec>,
}

/// Reads a whitespace-separated matrix file (one row per line; `#` and `%` start comments).
pub fn read_matrix_file(path: &Path) -> Result<Vec<Vec<f64>>, MatrixFileError> {
    let text =
        crate::limits::read_bounded(path, crate::limits::max_input_bytes()).map_err(|source| {
            MatrixFileError::Read {
                path: path.display().to_string(),
                source,
            }
        })?;
    let mut rows = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.split(['#', '%']).next().unwrap_or("");
        if line.trim().is_empty() {
            continue;
        }
        let mut row = Vec::new();
        for tok in line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|t| !t.is_empty())
        {
            let v: f64 = tok.parse().map_err(|_| MatrixFileError::NotANumber {
                path: path.display().to_string(),
                line: ln + 1,
                token: tok.to_string(),
            })?;
            row.push(v);
        }
        rows.push(row);
    }
    Ok(rows)
}

fn matrix(spec: &MatrixSpec, base: &Path, file: &str, key: &str) -> Result<Mat<f64>, ConfigError> {
    let err = |problem: ConfigProblem| ConfigError {
        file: file.to_string(),
        key: key.to_string(),
        problem: Box::new(problem),
    };
    let rows = match spec {
        MatrixSpec::Rows(r) => r.clone(),
        MatrixSpec::File(p) => {
            read_matrix_file(&base.join(p)).map_err(|e| err(ConfigProblem::MatrixFile(e)))?
        }
    };
    if rows.is_empty() {
        return Err(err(ConfigProblem::EmptyMatrix));
    }
    let n = rows.len();
    crate::limits::check_dense_dofs(n).map_err(|e| err(ConfigProblem::TooLarge(e)))?;
    for (i, r) in rows.iter().enumerate() {
        if r.len() != n {
            return Err(err(ConfigProblem::RaggedMatrix {
                rows: n,
                row: i,
                entries: r.len(),
            }));
        }
    }
    Ok(Mat::from_fn(n, n, |i, j| rows[i][j]))
}

fn system_error(e: SystemError, file: &str) -> ConfigError {
    let key = match &e {
        SystemError::NotSquare { matrix, .. }
        | SystemError::SizeMismatch { matrix, .. }
        | SystemError::NonFinite { matrix, .. }
        | SystemError::NotSymmetric { matrix, .. } => format!("system.{matrix}"),
        SystemError::SparseSizeMismatch { matrix, .. } => format!("system.{matrix}"),
        SystemError::MassNotPositiveDefinite | SystemError::Empty => "system.mass".into(),
        SystemError::BadDampingRatio { .. } => "system.modal_damping".into(),
    };
    ConfigError {
        file: file.into(),
        key,
        problem: Box::new(ConfigProblem::System(e)),
    }
}

/// Builds a general-system job from a parsed file.
pub fn system_job(
    f: &SystemFile,
    echo: toml::Table,
    base: &Path,
    file: &str,
) -> Result<FrcJob, ConfigError> {
    let sparse_input = [
        Some(&f.system.mass),
        Some(&f.system.stiffness),
        f.system.damping.as_ref(),
    ]
    .into_iter()
    .flatten()
    .any(MatrixSpec::is_mtx);
    if sparse_input {
        return sparse_system_job(f, echo, base, file);
    }
    let mass = matrix(&f.system.mass, base, file, "system.mass")?;
    let stiffness = matrix(&f.system.stiffness, base, file, "system.stiffness")?;
    let n = mass.nrows();
    let damping = match (&f.system.damping, &f.system.modal_damping) {
        (Some(_), Some(_)) => {
            return Err(ConfigError {
                file: file.into(),
                key: "system.modal_damping".into(),
                problem: Box::new(ConfigProblem::Exclusive {
                    one: "damping (a matrix)",
                    other: "modal_damping (ratios)",
                }),
            })
        }
        (Some(c), None) => Damping::Matrix(matrix(c, base, file, "system.damping")?),
        (None, Some(RatioSpec::Uniform(x))) => Damping::Modal(ModalDamping::Uniform(*x)),
        (None, Some(RatioSpec::PerMode(v))) => {
            if v.len() != n {
                return Err(ConfigError {
                    file: file.into(),
                    key: "system.modal_damping".into(),
                    problem: Box::new(ConfigProblem::RatioCount {
                        given: v.len(),
                        modes: n,
                    }),
                });
            }
            Damping::Modal(ModalDamping::PerMode(v.clone()))
        }
        (None, None) => Damping::None,
    };
    let mut system =
        LinearSystem::new(mass, stiffness, damping).map_err(|e| system_error(e, file))?;
    system.set_eigensolver(f.modal.eigensolver);
    system_job_rest(f, system, echo, file)
}

/// A matrix key as a sparse matrix: a `.mtx` file is read as such, a dense text file or an
/// inline matrix is converted. Returns the matrix and the file it came from (for messages).
fn sparse_matrix(
    spec: &MatrixSpec,
    base: &Path,
    file: &str,
    key: &str,
) -> Result<(faer::sparse::SparseColMat<usize, f64>, String), ConfigError> {
    match spec {
        MatrixSpec::File(p) if spec.is_mtx() => {
            let path = base.join(p);
            let m = crate::structure::mtx::read_mtx(&path).map_err(|e| ConfigError {
                file: file.into(),
                key: key.into(),
                problem: Box::new(ConfigProblem::Mtx(e)),
            })?;
            Ok((m.matrix, path.display().to_string()))
        }
        MatrixSpec::File(p) => Ok((
            crate::structure::sparse::from_dense(&matrix(spec, base, file, key)?),
            base.join(p).display().to_string(),
        )),
        MatrixSpec::Rows(_) => Ok((
            crate::structure::sparse::from_dense(&matrix(spec, base, file, key)?),
            "the inline matrix".into(),
        )),
    }
}

/// A general system whose matrices come (at least in part) from Matrix Market files: they
/// stay sparse ([`LinearSystem::new_sparse`]).
fn sparse_system_job(
    f: &SystemFile,
    echo: toml::Table,
    base: &Path,
    file: &str,
) -> Result<FrcJob, ConfigError> {
    let (stiffness, kfile) = sparse_matrix(&f.system.stiffness, base, file, "system.stiffness")?;
    let (mass, mfile) = sparse_matrix(&f.system.mass, base, file, "system.mass")?;
    let damping = f
        .system
        .damping
        .as_ref()
        .map(|c| sparse_matrix(c, base, file, "system.damping"))
        .transpose()?;
    let n = stiffness.nrows();
    let size_err =
        |matrix: &'static str, matrix_file: &str, rows: usize, cols: usize| ConfigError {
            file: file.into(),
            key: format!("system.{matrix}"),
            problem: Box::new(ConfigProblem::SizeMismatch {
                matrix,
                matrix_file: matrix_file.into(),
                rows,
                cols,
                stiffness_file: kfile.clone(),
                dofs: n,
            }),
        };
    // Both readers return square matrices (the Matrix Market reader and `matrix` refuse any
    // other), so only the sizes can differ.
    if mass.nrows() != n || mass.ncols() != n {
        return Err(size_err("mass", &mfile, mass.nrows(), mass.ncols()));
    }
    if let Some((c, cfile)) = &damping {
        if c.nrows() != n || c.ncols() != n {
            return Err(size_err("damping", cfile, c.nrows(), c.ncols()));
        }
    }
    let modal = match (&f.system.damping, &f.system.modal_damping) {
        (Some(_), Some(_)) => {
            return Err(ConfigError {
                file: file.into(),
                key: "system.modal_damping".into(),
                problem: Box::new(ConfigProblem::Exclusive {
                    one: "damping (a matrix)",
                    other: "modal_damping (ratios)",
                }),
            })
        }
        (None, Some(RatioSpec::Uniform(x))) => Damping::Modal(ModalDamping::Uniform(*x)),
        (None, Some(RatioSpec::PerMode(v))) => Damping::Modal(ModalDamping::PerMode(v.clone())),
        _ => Damping::None,
    };
    let mut system = LinearSystem::new_sparse(mass, stiffness, damping.map(|d| d.0), modal)
        .map_err(|e| {
            let mut ce = system_error(e, file);
            let which = match ce.key.as_str() {
                "system.mass" => Some(&mfile),
                "system.stiffness" => Some(&kfile),
                _ => None,
            };
            if let (Some(w), ConfigProblem::System(source)) = (which, ce.problem.as_ref()) {
                ce.problem = Box::new(ConfigProblem::SystemInFile {
                    matrix_file: w.clone(),
                    source: source.clone(),
                });
            }
            ce
        })?;
    system.set_eigensolver(f.modal.eigensolver);
    system_job_rest(f, system, echo, file)
}
