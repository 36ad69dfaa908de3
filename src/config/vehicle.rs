//! Vehicle configuration files: a preset (`crh3`, the default, or `paper`) with any key of it
//! overridden, in the layout of `presets/crh3.toml`.
//!
//! ```toml
//! preset = "paper"        # optional; "crh3" by default
//!
//! [vehicle.primary]
//! beta = 10.0
//!
//! [continuation]
//! omega_norm_start = 0.95 # ω/ω_c3; or omega_start / omega_end in rad/s
//! omega_norm_end = 1.05
//! ```

use super::{
    continuation_section, hb_section, typed, ConfigError, ConfigProblem, FrcJob, HbSection,
};
use crate::condense::receptance::ReceptanceMethod;
use crate::continuation::ContinuationSettings;
use crate::harmonic::hb::HbSettings;
use crate::model::fe_body::FeBody;
use crate::model::vehicle::{Contact, Vehicle, VehicleParams};
use crate::modes::modal::ModeSelection;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The embedded presets: name, TOML text.
pub const PRESETS: [(&str, &str); 2] = [
    ("crh3", include_str!("../../presets/crh3.toml")),
    ("paper", include_str!("../../presets/paper.toml")),
];

/// Modes retained by default (paper §4: "53 vibration modes of the vehicle system are
/// selected").
pub const DEFAULT_MODES: usize = 53;

/// `[modal]` of a vehicle file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleModalSection {
    /// Retained modes; default 53, or every mode when the model has fewer DOFs.
    pub modes: Option<i64>,
    /// Static residual flexibility of the truncated modes. Default true.
    pub residual_correction: bool,
    /// "auto" (default), "modal" or "direct".
    pub receptance: ReceptanceMethod,
}

impl Default for VehicleModalSection {
    fn default() -> Self {
        Self {
            modes: None,
            residual_correction: true,
            receptance: ReceptanceMethod::Auto,
        }
    }
}

/// A vehicle configuration file after the preset has been merged in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleFile {
    /// The preset the file starts from (`crh3` or `paper`; `crh3` when absent).
    pub preset: Option<String>,
    /// `[vehicle]`: the vehicle's parameters, the preset's where not given.
    pub vehicle: VehicleParams,
    /// `[modal]`: mode selection and receptance.
    #[serde(default)]
    pub modal: VehicleModalSection,
    /// `[harmonic_balance]`: harmonics and AFT samples.
    #[serde(default)]
    pub harmonic_balance: HbSection,
    /// Continuation keys; `omega_norm_start` / `omega_norm_end` (ω/ω_c3) stand in for
    /// `omega_start` / `omega_end` (rad/s).
    #[serde(default)]
    pub continuation: toml::Table,
}

/// Overlays `top` on `base`, recursively for tables; other values are replaced.
pub fn merge(base: &mut toml::Table, top: &toml::Table) {
    for (k, v) in top {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => merge(b, t),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The table of a preset, with the presets it builds on merged underneath.
pub fn preset_table(name: &str, file: &str) -> Result<toml::Table, ConfigError> {
    let text = PRESETS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| ConfigError {
            file: file.into(),
            key: "preset".into(),
            problem: Box::new(ConfigProblem::UnknownName {
                what: "preset",
                given: name.to_string(),
                allowed: PRESETS.iter().map(|(n, _)| n.to_string()).collect(),
            }),
        })?;
    let mut own: toml::Table = toml::from_str(text).expect("the embedded presets are valid TOML");
    match own.remove("preset") {
        Some(toml::Value::String(parent)) => {
            let mut base = preset_table(&parent, file)?;
            merge(&mut base, &own);
            Ok(base)
        }
        _ => Ok(own),
    }
}

/// True when a parsed configuration describes a vehicle (it has `[vehicle]` or `preset`).
pub fn is_vehicle(table: &toml::Table) -> bool {
    table.contains_key("vehicle") || table.contains_key("preset")
}

/// A vehicle job with the vehicle it was built from.
#[derive(Debug, Clone)]
pub struct VehicleJob {
    /// The frequency-response job of the vehicle.
    pub job: FrcJob,
    /// The vehicle, built and validated.
    pub vehicle: Vehicle,
    /// Advice that does not stop the run (such as too few harmonics above the highest
    /// excited one), for the caller to print.
    pub warnings: Vec<String>,
}

impl VehicleJob {
    /// Stands the job's vehicle on the track `receptance` (m/N per wheelset): the vehicle's
    /// model and the job's gain the coupling ([`Vehicle::track_coupling`]) and the outputs
    /// `rail_1 … rail_4`, and the symmetry blocks become the fore–aft mirror's
    /// ([`Vehicle::symmetry_blocks`]).
    ///
    /// # Errors
    /// `wheelset.contact = "none"`: there is no contact spring to couple through.
    pub fn stand_on_track(
        &mut self,
        receptance: std::sync::Arc<dyn crate::model::track::TrackReceptance>,
    ) -> Result<(), crate::model::vehicle::VehicleError> {
        self.vehicle.stand_on_track(receptance)?;
        // The Hertz contact elements now reach the rail displacements.
        self.job.model.elements = self.vehicle.model.elements.clone();
        let coupling = self
            .vehicle
            .model
            .track
            .clone()
            .expect("the vehicle was just coupled");
        self.job
            .model
            .couple_track(coupling)
            .expect("the job's model is the vehicle's");
        self.job.symmetry = self.vehicle.symmetry_blocks();
        Ok(())
    }
}

/// Builds a vehicle job from a user table (already overridden) on top of its preset; data
/// files (`[vehicle.body.modal_data]`) are relative to the working directory.
pub fn vehicle_job(user: &toml::Table, file: &str) -> Result<VehicleJob, ConfigError> {
    vehicle_job_in(user, file, Path::new(""))
}

/// [`vehicle_job`], with data files relative to `base` (the config file's directory).
pub fn vehicle_job_in(
    user: &toml::Table,
    file: &str,
    base: &Path,
) -> Result<VehicleJob, ConfigError> {
    let preset = match user.get("preset") {
        None => "crh3".to_string(),
        Some(toml::Value::String(s)) => s.clone(),
        Some(other) => {
            return Err(ConfigError {
                file: file.into(),
                key: "preset".into(),
                problem: Box::new(ConfigProblem::WrongType {
                    expected: "a string such as \"paper\"",
                    got: other.to_string(),
                }),
            })
        }
    };
    let mut table = preset_table(&preset, file)?;
    merge(&mut table, user);
    table.insert("preset".into(), toml::Value::String(preset));
    let mut parsed: VehicleFile = typed(&table, "", file, true)?;
    check_coil_stiffness(user, &parsed, file)?;
    if let Some(md) = &parsed.vehicle.body.modal_data {
        // FE modal data replace a preset's bending_frequencies (the paper preset has them); a
        // user who gives both is told to choose.
        let user_body = user
            .get("vehicle")
            .and_then(|v| v.get("body"))
            .and_then(|b| b.as_table());
        if !user_body.is_some_and(|b| b.contains_key("bending_frequencies")) {
            parsed.vehicle.body.bending_frequencies = None;
        }
        let fe = FeBody::read(md, base, &parsed.vehicle).map_err(|e| ConfigError {
            file: file.into(),
            key: format!("vehicle.{}", e.key),
            problem: Box::new(ConfigProblem::Vehicle(e)),
        })?;
        if let Some(md) = parsed.vehicle.body.modal_data.as_mut() {
            md.loaded = Some(fe);
        }
    }
    let vehicle = Vehicle::build(&parsed.vehicle).map_err(|e| ConfigError {
        file: file.into(),
        key: format!("vehicle.{}", e.key),
        problem: Box::new(ConfigProblem::Vehicle(e)),
    })?;
    check_hertz_stiffness(user, &parsed, &vehicle, file)?;
    let (harmonics, samples) = hb_section(&parsed.harmonic_balance, file)?;
    if parsed.vehicle.wheelset.contact == Contact::HertzNonlinear {
        check_hertz_samples(samples, harmonics, file)?;
    }
    let (highest, source_key) = parsed.vehicle.excitation.highest_harmonic();
    if highest > harmonics {
        return Err(ConfigError {
            file: file.into(),
            key: "harmonic_balance.harmonics".into(),
            problem: Box::new(ConfigProblem::HarmonicsBelowExcitation {
                harmonics,
                source_key: source_key.to_string(),
                highest,
            }),
        });
    }
    let warnings = parsed.vehicle.excitation.harmonic_warnings(harmonics);
    let n = vehicle.dofs.total;
    let modes = match parsed.modal.modes {
        None => ModeSelection::Count(DEFAULT_MODES.min(n)),
        Some(m) if m < 1 || m as usize > n => {
            return Err(ConfigError {
                file: file.into(),
                key: "modal.modes".into(),
                problem: Box::new(ConfigProblem::OutOfRange {
                    value: m,
                    min: 1,
                    max: n as i64,
                    why: format!("the model has {n} DOFs"),
                }),
            })
        }
        Some(m) => ModeSelection::Count(m as usize),
    };
    let continuation = continuation_from(&parsed.continuation, vehicle.derived.omega_c3, file)?;
    Ok(VehicleJob {
        job: FrcJob {
            model: vehicle.model.clone(),
            hb: HbSettings {
                harmonics,
                samples,
                modes,
                receptance: parsed.modal.receptance,
                residual_correction: parsed.modal.residual_correction,
            },
            continuation,
            symmetry: vehicle.symmetry_blocks(),
            kind: super::JobKind::Vehicle,
            echo: table,
            source: file.to_string(),
        },
        vehicle,
        warnings,
    })
}

/// The fewest AFT samples per period that `hertz_nonlinear` accepts with `h` harmonics:
/// `8·(2h + 1)`. The force is C¹ with a jump of its curvature at lift-off, so the AFT error of
/// its coefficients falls about as N^{−2.5}: on an orbit 21 % of its period off the rail
/// (H = 25) it is 1.1e-6 W at 4·(2H+1) samples, 1.9e-7 W at 8·(2H+1) and 3.0e-8 W at the
/// default 16·(2H+1) (docs/contact.md, `tests/hertz.rs`).
pub fn hertz_min_samples(h: usize) -> usize {
    8 * (2 * h + 1)
}

/// `harmonic_balance.time_samples`, when given with `hertz_nonlinear`, must be at least
/// [`hertz_min_samples`] (the default, `max(256, 16·(2H+1))`, always is).
fn check_hertz_samples(samples: Option<usize>, h: usize, file: &str) -> Result<(), ConfigError> {
    let min = hertz_min_samples(h);
    match samples {
        Some(n) if n < min => Err(ConfigError {
            file: file.into(),
            key: "harmonic_balance.time_samples".into(),
            problem: Box::new(ConfigProblem::OutOfRange {
                value: n as i64,
                min: min as i64,
                max: 1 << 16,
                why: "at least 8·(2·harmonics + 1) for the non-smooth Hertz contact \
                      (wheelset.contact = \"hertz_nonlinear\"), whose lift-off the AFT must \
                      resolve"
                    .into(),
            }),
        }),
        _ => Ok(()),
    }
}

/// With `contact = "hertz_nonlinear"`, `contact_stiffness` is the tangent of Hertz's law at the
/// axle load, derived from `wheel_radius`; a `contact_stiffness` that the user gave as well must
/// agree with it within 1 % (the preset's value is replaced silently).
fn check_hertz_stiffness(
    user: &toml::Table,
    parsed: &VehicleFile,
    vehicle: &Vehicle,
    file: &str,
) -> Result<(), ConfigError> {
    let w = &parsed.vehicle.wheelset;
    if w.contact != Contact::HertzNonlinear {
        return Ok(());
    }
    let given = user
        .get("vehicle")
        .and_then(|v| v.get("wheelset"))
        .and_then(|p| p.get("contact_stiffness"))
        .is_some();
    if !given {
        return Ok(());
    }
    let tangent = vehicle.params.wheelset.contact_stiffness;
    if (w.contact_stiffness - tangent).abs() <= 0.01 * tangent {
        return Ok(());
    }
    Err(ConfigError {
        file: file.into(),
        key: "vehicle.wheelset.contact_stiffness".into(),
        problem: Box::new(ConfigProblem::Vehicle(
            crate::model::vehicle::VehicleError::new(
                "wheelset.contact_stiffness",
                crate::model::vehicle::VehicleProblem::Implausible {
                    value: w.contact_stiffness,
                    min: 0.99 * tangent,
                    max: 1.01 * tangent,
                    unit: "N/m",
                    reason:
                        "with contact = \"hertz_nonlinear\" it is derived from wheel_radius as \
                         the tangent 1.5 C_H^(2/3) W^(1/3) of Hertz's law at the axle load; \
                         leave it out or give the tangent within 1 %",
                },
            ),
        )),
    })
}

/// With `[vehicle.primary.coil]`, the coils set K_pz; a `primary.stiffness` that the user gave
/// as well must agree with them within 1 %.
fn check_coil_stiffness(
    user: &toml::Table,
    parsed: &VehicleFile,
    file: &str,
) -> Result<(), ConfigError> {
    let Some(coil) = &parsed.vehicle.primary.coil else {
        return Ok(());
    };
    let given = user
        .get("vehicle")
        .and_then(|v| v.get("primary"))
        .and_then(|p| p.get("stiffness"))
        .is_some();
    if !given {
        return Ok(());
    }
    coil.resolve()
        .and_then(|c| c.check_stiffness(parsed.vehicle.primary.stiffness))
        .map_err(|e| ConfigError {
            file: file.into(),
            key: format!("vehicle.{}", e.key),
            problem: Box::new(ConfigProblem::Vehicle(e)),
        })
}

/// Continuation settings from a `[continuation]` table where the range may be given as
/// `omega_norm_start` / `omega_norm_end` (× ω_c3).
pub fn continuation_from(
    t: &toml::Table,
    omega_c3: f64,
    file: &str,
) -> Result<ContinuationSettings, ConfigError> {
    let mut t = t.clone();
    for (norm, abs, one, other) in [
        (
            "omega_norm_start",
            "omega_start",
            "omega_norm_start (ω/ω_c3)",
            "omega_start (rad/s)",
        ),
        (
            "omega_norm_end",
            "omega_end",
            "omega_norm_end (ω/ω_c3)",
            "omega_end (rad/s)",
        ),
    ] {
        if let Some(v) = t.remove(norm) {
            if t.contains_key(abs) {
                return Err(ConfigError {
                    file: file.into(),
                    key: format!("continuation.{norm}"),
                    problem: Box::new(ConfigProblem::Exclusive { one, other }),
                });
            }
            let x = v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .ok_or_else(|| ConfigError {
                    file: file.into(),
                    key: format!("continuation.{norm}"),
                    problem: Box::new(ConfigProblem::WrongType {
                        expected: "a number (ω/ω_c3)",
                        got: v.to_string(),
                    }),
                })?;
            t.insert(abs.into(), toml::Value::Float(x * omega_c3));
        }
    }
    let settings: ContinuationSettings =
        toml::Value::Table(t)
            .try_into()
            .map_err(|source: toml::de::Error| ConfigError {
                file: file.into(),
                key: "continuation".into(),
                problem: Box::new(ConfigProblem::Layout { source }),
            })?;
    continuation_section(&settings, file)?;
    Ok(settings)
}

/// Loads a vehicle job: the embedded default vehicle when `path` is `None`.
pub fn load_vehicle_job(
    path: Option<&std::path::Path>,
    overrides: &[String],
) -> Result<VehicleJob, ConfigError> {
    let (file, mut table) = match path {
        Some(p) => {
            let file = p.display().to_string();
            let (t, _) = super::load_table(p, &[])?;
            (file, t)
        }
        None => ("<default vehicle>".to_string(), toml::Table::new()),
    };
    super::apply_overrides(&mut table, overrides, &file)?;
    let base = path.and_then(Path::parent).unwrap_or(Path::new(""));
    vehicle_job_in(&table, &file, base)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CRH3 preset file and the library defaults describe the same vehicle.
    #[test]
    fn crh3_preset_equals_the_library_defaults() {
        let t = preset_table("crh3", "crh3").unwrap();
        let v: VehicleParams = t["vehicle"].clone().try_into().unwrap();
        assert_eq!(v, VehicleParams::default());
    }

    /// The paper preset file and `VehicleParams::paper()` agree.
    #[test]
    fn paper_preset_equals_the_library_paper_params() {
        let t = preset_table("paper", "paper").unwrap();
        let v: VehicleParams = t["vehicle"].clone().try_into().unwrap();
        assert_eq!(v, VehicleParams::paper());
    }
}
