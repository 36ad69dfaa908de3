//! The file set of `railvib frc`, one definition for the CLI and the Python package: a
//! vehicle's curve carries its normalised frequency, γ and the engineering quantities as extra
//! columns and its `frc_engineering` panel; a general system's carries the outputs alone.

use super::frc::{self as frc_out, Column};
use super::plot::PlotError;
use super::{engineering as eng_out, vehicle as veh_out, FileSet};
use crate::config::Loaded;
use crate::jobs::frc::FrcResult;
use crate::model::vehicle::Vehicle;

/// The columns of `frc.csv` between `omega` and the outputs: for a vehicle `omega_norm`, γ and
/// the engineering quantities ([`veh_out::columns`], [`eng_out::columns`]); none otherwise.
pub fn extra_columns(result: &FrcResult, vehicle: Option<&Vehicle>) -> Vec<Column> {
    match vehicle {
        Some(v) => [veh_out::columns(result, v), eng_out::columns(result, v)].concat(),
        None => Vec::new(),
    }
}

/// The model section of `frc.json`: the vehicle's derived values and engineering summary, or
/// null for a general system.
pub fn model_json(result: &FrcResult, vehicle: Option<&Vehicle>) -> serde_json::Value {
    match vehicle {
        Some(v) => serde_json::json!({
            "vehicle": veh_out::json(v),
            "engineering": eng_out::json(result, v),
        }),
        None => serde_json::Value::Null,
    }
}

/// `frc.json` of a curve (the run's echo and source from `loaded`).
pub fn record(loaded: &Loaded, result: &FrcResult) -> Vec<u8> {
    let job = loaded.job();
    frc_out::frc_json(
        result,
        &job.echo,
        &job.source,
        model_json(result, loaded.vehicle()),
    )
}

/// Every file of `railvib frc`: `frc.csv`, `frc.json`, `frc.svg`/`.png`, for a vehicle
/// `frc_engineering.svg`/`.png`, and `frc_harmonics.csv`.
pub fn files(loaded: &Loaded, result: &FrcResult, title: &str) -> Result<FileSet, PlotError> {
    let vehicle = loaded.vehicle();
    let mut files = FileSet::new();
    files.add(
        "frc.csv",
        frc_out::frc_csv(result, &extra_columns(result, vehicle)),
    );
    files.add("frc.json", record(loaded, result));
    match vehicle {
        Some(v) => {
            frc_out::add_plots(&mut files, "frc", &veh_out::figures(result, v, title))?;
            let w = v.derived.omega_c3;
            let panels = eng_out::figures(result, v, title, &|r| r.omega / w, "ω / ω_c3");
            frc_out::add_plots(&mut files, "frc_engineering", &panels)?;
        }
        None => {
            let t = format!("{title} — H = {}", result.info.harmonics);
            frc_out::add_plots(&mut files, "frc", &[frc_out::frc_figure(result, &t)])?;
        }
    }
    files.add("frc_harmonics.csv", frc_out::harmonics_csv(result));
    Ok(files)
}
