//! A car body from FE modal data: natural frequencies, modal masses and the vertical mode-shape
//! values at the points where the vehicle attaches to it, read from two CSV files as FE tools
//! export them (docs/fe-modal-body.md).
//!
//! With the modal coordinates `q_j` of the free–free body, the vertical displacement at a
//! point P is `u(P) = Σ_j ψ_j(P) q_j`, where `ψ_j = φ_j/√m_j` is the mass-normalised shape (φ_j
//! as exported, `m_j` its modal mass, kg). The body then contributes `M = I` and
//! `K = diag(ω_j²)` (rad²/s²) on its modal DOFs, and every suspension and output point is a
//! weight vector over them. Modes are ordered rigid bounce, rigid pitch, then the elastic modes
//! by ascending frequency, as the beam body's are.
//!
//! # Files
//! `modes` (one row per mode):
//! ```text
//! mode,frequency_hz,modal_mass_kg
//! 1,0,44000
//! 2,0,2.25e6
//! 7,10.0,11000
//! ```
//! `mode` is a label (an FE mode number, or any text), `frequency_hz` the natural frequency
//! (Hz; below [`RIGID_HZ`] in magnitude the mode is rigid), `modal_mass_kg` the modal mass
//! `φᵀMφ` of the exported shape (kg); without that column the shapes are mass-normalised.
//!
//! `shapes` (one row per point):
//! ```text
//! node,x_m,mode_1,mode_2,mode_7
//! front_pivot,3.7,…
//! ```
//! `node` labels the point, `x_m` (optional) is its station from the front end (m), and then
//! one column per mode, headed `mode_<label>` in the order of the `modes` file: the vertical
//! displacement of that mode's exported shape at the point (m per unit modal coordinate).
//!
//! The points used are the front and rear secondary-suspension pivots and the centre (the
//! `carbody` output and the comfort points); `front_pivot`, `rear_pivot` and `centre` name
//! their rows. Modes that do not move any of them vertically (lateral, torsion or roll modes of
//! a 3-D FE body) are decoupled from this vertical-plane vehicle and are left out, and said so.

use super::vehicle::{VehicleError, VehicleParams, VehicleProblem};
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A mode whose frequency is below this in magnitude (Hz) is a rigid-body mode. FE solvers
/// return rigid modes at round-off frequencies, often 1e-4 Hz or an imaginary value written as
/// a small negative one; the lowest bending mode of a car body is near 10 Hz.
pub const RIGID_HZ: f64 = 0.01;

/// A mode counts as moving the attachment points when its largest mass-normalised value at
/// them is above this fraction of the largest over all modes and points.
pub const DECOUPLED_TOLERANCE: f64 = 1e-9;

/// The station check: a point's `x_m` must lie within this fraction of the body length of the
/// station that the vehicle parameters put it at.
pub const STATION_TOLERANCE: f64 = 1e-3;

/// The car body's mass implied by the rigid bounce mode must agree with `body.mass` within this
/// fraction (the mass sets the static deflection and the axle load).
pub const MASS_TOLERANCE: f64 = 0.01;

/// `[vehicle.body.modal_data]`: where the FE modal data are, and which rows are the points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModalDataFiles {
    /// The modes file (CSV: mode, frequency_hz, modal_mass_kg), relative to the config file.
    pub modes: PathBuf,
    /// The shapes file (CSV: node, x_m, `mode_<label>`…), relative to the config file.
    pub shapes: PathBuf,
    /// The `node` of the front secondary-suspension pivot. Default "front_pivot".
    #[serde(default = "front_default")]
    pub front_pivot: NodeLabel,
    /// The `node` of the rear pivot. Default "rear_pivot".
    #[serde(default = "rear_default")]
    pub rear_pivot: NodeLabel,
    /// The `node` of the car body's centre. Default "centre".
    #[serde(default = "centre_default")]
    pub centre: NodeLabel,
    /// The data as read (filled by the configuration loader, or by [`FeBody::read`]).
    #[serde(skip)]
    pub loaded: Option<FeBody>,
}

fn front_default() -> NodeLabel {
    NodeLabel::Text("front_pivot".into())
}
fn rear_default() -> NodeLabel {
    NodeLabel::Text("rear_pivot".into())
}
fn centre_default() -> NodeLabel {
    NodeLabel::Text("centre".into())
}

/// A node label in TOML: an FE node number or a text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum NodeLabel {
    /// An FE node number.
    Number(i64),
    /// A named point of the modal data (such as `centre`).
    Text(String),
}

impl NodeLabel {
    fn text(&self) -> String {
        match self {
            NodeLabel::Number(n) => n.to_string(),
            NodeLabel::Text(s) => s.clone(),
        }
    }
}

/// The three attachment points of the car body, in this order.
pub const POINTS: [&str; 3] = ["front_pivot", "rear_pivot", "centre"];

/// A car body read from FE modal data, reduced to what the vertical vehicle needs.
#[derive(Debug, Clone, PartialEq)]
pub struct FeBody {
    /// Labels of the kept modes: bounce, pitch, then elastic by ascending frequency.
    pub labels: Vec<String>,
    /// ω of each kept mode (rad/s); 0 for the two rigid ones.
    pub omega: Vec<f64>,
    /// Mass-normalised vertical shape values (m/√kg): rows front pivot, rear pivot, centre;
    /// one column per kept mode.
    pub shapes: Mat<f64>,
    /// The mass implied by the bounce mode, 1/ψ_bounce² (kg).
    pub mass: f64,
    /// Modes left out because they do not move any attachment point.
    pub dropped: Vec<String>,
}

fn err(key: &str, problem: VehicleProblem) -> VehicleError {
    VehicleError::new(format!("body.modal_data.{key}"), problem)
}

/// Parses a number, with the file, line and column in the error.
fn number(key: &str, path: &Path, line: u64, column: &str, s: &str) -> Result<f64, VehicleError> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(err(
            key,
            VehicleProblem::NotANumber {
                path: path.to_path_buf(),
                line,
                column: column.to_string(),
                text: s.to_string(),
            },
        )),
    }
}

/// A CSV record with its line number.
type CsvRow = (u64, Vec<String>);

fn read_csv(key: &str, path: &Path) -> Result<(Vec<String>, Vec<CsvRow>), VehicleError> {
    let io = |e: &dyn std::fmt::Display| {
        err(
            key,
            VehicleProblem::CsvRead {
                path: path.to_path_buf(),
                error: e.to_string(),
            },
        )
    };
    let meta = std::fs::metadata(path).map_err(|e| io(&e))?;
    if !meta.is_file() {
        return Err(err(
            key,
            VehicleProblem::NotAFile {
                path: path.to_path_buf(),
            },
        ));
    }
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_path(path)
        .map_err(|e| io(&e))?;
    let header: Vec<String> = r
        .headers()
        .map_err(|e| io(&e))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| io(&e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        rows.push((line, rec.iter().map(str::to_string).collect()));
    }
    if rows.is_empty() {
        return Err(err(
            key,
            VehicleProblem::NoRows {
                path: path.to_path_buf(),
            },
        ));
    }
    Ok((header, rows))
}

impl FeBody {
    /// Reads the two files of `spec` (paths relative to `base`) and checks them against the
    /// vehicle's geometry and mass in `params`.
    pub fn read(
        spec: &ModalDataFiles,
        base: &Path,
        params: &VehicleParams,
    ) -> Result<Self, VehicleError> {
        let modes_path = base.join(&spec.modes);
        let shapes_path = base.join(&spec.shapes);
        let (mh, mrows) = read_csv("modes", &modes_path)?;
        let col = |h: &[String], name: &str| h.iter().position(|c| c == name);
        let (Some(cm), Some(cf)) = (col(&mh, "mode"), col(&mh, "frequency_hz")) else {
            return Err(err(
                "modes",
                VehicleProblem::ModesHeader {
                    path: modes_path,
                    header: mh,
                },
            ));
        };
        let cmass = col(&mh, "modal_mass_kg");
        let mut labels = Vec::new();
        let mut hz = Vec::new();
        let mut modal_mass = Vec::new();
        for (line, row) in &mrows {
            let label = row[cm].clone();
            if labels.contains(&label) {
                return Err(err(
                    "modes",
                    VehicleProblem::DuplicateMode {
                        path: modes_path,
                        line: *line,
                        label,
                    },
                ));
            }
            let f = number("modes", &modes_path, *line, "frequency_hz", &row[cf])?;
            let m = match cmass {
                Some(c) => {
                    let m = number("modes", &modes_path, *line, "modal_mass_kg", &row[c])?;
                    if m <= 0.0 {
                        return Err(err(
                            "modes",
                            VehicleProblem::ModalMassNotPositive {
                                path: modes_path,
                                line: *line,
                                label,
                                value: m,
                            },
                        ));
                    }
                    m
                }
                None => 1.0,
            };
            if f <= -RIGID_HZ {
                return Err(err(
                    "modes",
                    VehicleProblem::NegativeFrequency {
                        path: modes_path,
                        line: *line,
                        label,
                        value: f,
                        rigid_hz: RIGID_HZ,
                    },
                ));
            }
            labels.push(label);
            hz.push(if f.abs() < RIGID_HZ { 0.0 } else { f });
            modal_mass.push(m);
        }
        let (sh, srows) = read_csv("shapes", &shapes_path)?;
        let Some(cn) = col(&sh, "node") else {
            return Err(err(
                "shapes",
                VehicleProblem::NoNodeColumn { path: shapes_path },
            ));
        };
        let cx = col(&sh, "x_m");
        let mode_cols: Vec<(usize, &String)> = sh
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != cn && Some(*i) != cx)
            .collect();
        let expected: Vec<String> = labels.iter().map(|l| format!("mode_{l}")).collect();
        let got: Vec<String> = mode_cols.iter().map(|(_, h)| (*h).clone()).collect();
        if got != expected {
            return Err(err(
                "shapes",
                VehicleProblem::ModeColumns {
                    shapes: shapes_path,
                    modes: modes_path,
                    expected,
                    got,
                },
            ));
        }
        let wanted = [&spec.front_pivot, &spec.rear_pivot, &spec.centre];
        let keys = ["front_pivot", "rear_pivot", "centre"];
        let c = params.body.length / 2.0;
        let a = params.body.pivot_half_distance;
        let stations = [c - a, c + a, c];
        let n = labels.len();
        let mut shapes = Mat::<f64>::zeros(3, n);
        for (p, node) in wanted.iter().enumerate() {
            let node = node.text();
            let Some((line, row)) = srows.iter().find(|(_, r)| r[cn] == node) else {
                return Err(err(
                    keys[p],
                    VehicleProblem::UnknownNode {
                        node,
                        path: shapes_path,
                    },
                ));
            };
            if let Some(cx) = cx {
                let x = number("shapes", &shapes_path, *line, "x_m", &row[cx])?;
                let tolerance = STATION_TOLERANCE * params.body.length;
                if (x - stations[p]).abs() > tolerance {
                    return Err(err(
                        keys[p],
                        VehicleProblem::StationMismatch {
                            node,
                            x,
                            path: shapes_path,
                            point: keys[p],
                            station: stations[p],
                            tolerance,
                        },
                    ));
                }
            }
            for (j, (ci, h)) in mode_cols.iter().enumerate() {
                let v = number("shapes", &shapes_path, *line, h, &row[*ci])?;
                shapes[(p, j)] = v / modal_mass[j].sqrt();
            }
        }
        Self::reduce(labels, hz, shapes, params, &modes_path)
    }

    /// Leaves out the decoupled modes, puts the rigid pair in the bounce/pitch form, orders the
    /// elastic modes and checks the mass.
    fn reduce(
        labels: Vec<String>,
        hz: Vec<f64>,
        shapes: Mat<f64>,
        params: &VehicleParams,
        modes_path: &Path,
    ) -> Result<Self, VehicleError> {
        let n = labels.len();
        let scale = (0..n)
            .flat_map(|j| (0..3).map(move |p| (p, j)))
            .map(|(p, j)| shapes[(p, j)].abs())
            .fold(0.0, f64::max);
        let moves = |j: usize| (0..3).any(|p| shapes[(p, j)].abs() > DECOUPLED_TOLERANCE * scale);
        let mut dropped = Vec::new();
        let mut rigid = Vec::new();
        let mut elastic = Vec::new();
        for j in 0..n {
            if !moves(j) {
                dropped.push(labels[j].clone());
            } else if hz[j] == 0.0 {
                rigid.push(j);
            } else {
                elastic.push(j);
            }
        }
        if rigid.len() != 2 {
            return Err(err(
                "modes",
                VehicleProblem::RigidModeCount {
                    path: modes_path.to_path_buf(),
                    found: rigid.len(),
                    rigid_hz: RIGID_HZ,
                },
            ));
        }
        elastic.sort_by(|&i, &j| hz[i].total_cmp(&hz[j]));
        // Any orthogonal combination of the two mass-normalised rigid modes is again such a
        // pair. The one whose first member has equal values at the two pivots (which lie
        // symmetric about the centre) is the uniform bounce; its partner is the pitch.
        let (r0, r1) = (rigid[0], rigid[1]);
        let d0 = shapes[(0, r0)] - shapes[(1, r0)];
        let d1 = shapes[(0, r1)] - shapes[(1, r1)];
        let (s, c) = if d0 == 0.0 {
            (0.0, 1.0)
        } else {
            let h = d0.hypot(d1);
            (-d0 / h, d1 / h)
        };
        // bounce = c·ψ_r0 + s·ψ_r1 has d = c·d0 + s·d1 = 0; pitch = −s·ψ_r0 + c·ψ_r1.
        let mut kept = Mat::<f64>::zeros(3, 2 + elastic.len());
        for p in 0..3 {
            let b = c * shapes[(p, r0)] + s * shapes[(p, r1)];
            let t = -s * shapes[(p, r0)] + c * shapes[(p, r1)];
            let sign = if c * shapes[(2, r0)] + s * shapes[(2, r1)] < 0.0 {
                -1.0
            } else {
                1.0
            };
            kept[(p, 0)] = sign * b;
            kept[(p, 1)] = t;
        }
        // Pitch positive at the rear pivot (x − c > 0 there), as the beam body's.
        if kept[(1, 1)] < 0.0 {
            for p in 0..3 {
                kept[(p, 1)] = -kept[(p, 1)];
            }
        }
        for (k, &j) in elastic.iter().enumerate() {
            for p in 0..3 {
                kept[(p, 2 + k)] = shapes[(p, j)];
            }
        }
        let bounce = kept[(2, 0)];
        let mass = 1.0 / (bounce * bounce);
        let given = params.body.mass;
        if ((mass - given) / given).abs() > MASS_TOLERANCE {
            return Err(VehicleError::new(
                "body.mass",
                VehicleProblem::BodyMass {
                    given,
                    implied: mass,
                    path: modes_path.to_path_buf(),
                    tolerance: MASS_TOLERANCE,
                },
            ));
        }
        let mut out_labels = vec![labels[r0].clone(), labels[r1].clone()];
        let mut omega = vec![0.0, 0.0];
        for &j in &elastic {
            out_labels.push(labels[j].clone());
            omega.push(2.0 * std::f64::consts::PI * hz[j]);
        }
        Ok(Self {
            labels: out_labels,
            omega,
            shapes: kept,
            mass,
            dropped,
        })
    }

    /// Number of kept modes (the body's DOFs in the vehicle).
    pub fn modes(&self) -> usize {
        self.omega.len()
    }

    /// Weights `(body DOF, ψ)` of the vertical displacement at point `p` of [`POINTS`].
    pub fn point_weights(&self, p: usize) -> Vec<(usize, f64)> {
        (0..self.modes())
            .map(|j| (j, self.shapes[(p, j)]))
            .collect()
    }
}

/// A row of the exported shapes file: the node label, its station x (m) and the weights of its
/// deflection over the body DOFs.
pub type ExportPoint = (String, f64, Vec<(usize, f64)>);

/// The two CSV files (modes, shapes) that describe a car body with mass-normalised shapes
/// `body_modes` (over the body DOFs, `[bounce, pitch, elastic…]`), elastic frequencies
/// `omega` (rad/s), and the weights of the three [`POINTS`] and of any further `(label, x,
/// weights)` rows: the layout that [`FeBody::read`] reads back.
pub fn export_csv(
    body_modes: &Mat<f64>,
    omega: &[f64],
    points: &[ExportPoint],
) -> (Vec<u8>, Vec<u8>) {
    let n = body_modes.ncols();
    let mut modes = String::from("mode,frequency_hz,modal_mass_kg\n");
    for j in 0..n {
        let f = if j < 2 {
            0.0
        } else {
            omega[j - 2] / (2.0 * std::f64::consts::PI)
        };
        modes.push_str(&format!("{},{f},1\n", j + 1));
    }
    let mut shapes = String::from("node,x_m");
    for j in 0..n {
        shapes.push_str(&format!(",mode_{}", j + 1));
    }
    shapes.push('\n');
    for (label, x, w) in points {
        shapes.push_str(&format!("{label},{x}"));
        for j in 0..n {
            let v: f64 = w.iter().map(|&(d, c)| c * body_modes[(d, j)]).sum();
            shapes.push_str(&format!(",{v:e}"));
        }
        shapes.push('\n');
    }
    (modes.into_bytes(), shapes.into_bytes())
}
