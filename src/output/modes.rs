//! The natural frequencies of `railvib modes`: the table for the terminal and `modes.csv`,
//! `modes.json` (and, for a vehicle, the car body's FE modal data `carbody_modes.csv`,
//! `carbody_shapes.csv`).
//!
//! For a vehicle each mode carries the label of where its kinetic energy sits, and B1–B5 are
//! set beside the paper's Table 1; for a general system each mode has its frequency ω_j
//! (rad/s and Hz), its damping ratio ξ_j and the eigensolver's residual
//! `‖Kφ − ω²Mφ‖ / ‖Kφ‖`.

use super::frc::num;
use super::{engineering as eng_out, vehicle as veh_out, FileSet, TableError};
use crate::model::vehicle::{BodyModel, Vehicle};
use crate::modes::modal::{EigenSolver, ModalBasis};
use std::fmt::Write;

/// The table for the terminal and the files of a vehicle's modes; `echo` is the
/// configuration echoed into `modes.json`.
pub fn vehicle(
    v: &Vehicle,
    modes: &ModalBasis,
    echo: &toml::Table,
) -> Result<(String, FileSet), TableError> {
    let mut text = String::new();
    let mut files = FileSet::new();
    for line in eng_out::coil_lines(v) {
        let _ = writeln!(text, "{line}");
    }
    let rows = veh_out::mode_rows(v, modes);
    let _ = writeln!(
        text,
        "{:>5} {:>12} {:>10}  {:<18} {:>7}",
        "mode", "f (Hz)", "ω/ω_c3", "label", "share"
    );
    for r in &rows {
        let mark = if r.index <= modes.retained {
            ""
        } else {
            "  (truncated)"
        };
        let _ = writeln!(
            text,
            "{:>5} {:>12.4} {:>10.5}  {:<18} {:>7.3}{mark}",
            r.index, r.hz, r.ratio, r.label, r.share
        );
    }
    let t1 = veh_out::table1(v, modes);
    let _ = writeln!(
        text,
        "\nbending modes of the vehicle system against the paper's Table 1:"
    );
    let _ = writeln!(
        text,
        "{:>4} {:>12} {:>10} {:>10}",
        "", "f (Hz)", "ω/ω_c3", "Table 1"
    );
    for (k, hz, ratio, paper) in &t1 {
        let _ = writeln!(
            text,
            "{:>4} {hz:>12.4} {ratio:>10.4} {paper:>10.2}",
            format!("B{k}")
        );
    }
    files.add("modes.csv", veh_out::modes_csv(&rows, modes.retained));
    let json = serde_json::json!({
        "config": echo,
        "vehicle": veh_out::json(v),
        "retained": modes.retained,
        "rigid_body_modes": modes.rigid,
        "modes": rows.iter().map(|r| serde_json::json!({"mode": r.index, "frequency_hz": r.hz, "omega_norm": r.ratio, "label": r.label, "energy_share": r.share})).collect::<Vec<_>>(),
        "table1": t1.iter().map(|(k, hz, ratio, paper)| serde_json::json!({"mode": format!("B{k}"), "frequency_hz": hz, "omega_norm": ratio, "paper": paper})).collect::<Vec<_>>(),
    });
    files.add("modes.json", serde_json::to_vec_pretty(&json)?);
    if let BodyModel::Fe(fe) = &v.body {
        let _ = writeln!(
            text,
            "\ncar body from FE modal data: {} modes kept (mass {:.6e} kg from the \
             bounce mode){}",
            fe.modes(),
            fe.mass,
            if fe.dropped.is_empty() {
                String::new()
            } else {
                format!(
                    "; left out, as they do not move the pivots or the centre: {}",
                    fe.dropped.join(", ")
                )
            }
        );
    }
    let (body_modes, body_shapes) = v.body_modal_data();
    files.add("carbody_modes.csv", body_modes);
    files.add("carbody_shapes.csv", body_shapes);
    Ok((text, files))
}

/// The table for the terminal and the files of a general system's modes (`dofs` DOFs);
/// `echo` is the configuration echoed into `modes.json`.
pub fn system(
    modes: &ModalBasis,
    dofs: usize,
    echo: &toml::Table,
) -> Result<(String, FileSet), TableError> {
    let mut text = String::new();
    let mut files = FileSet::new();
    let _ = writeln!(
        text,
        "eigensolver: {} ({} DOFs, {} modes computed, {} rigid); max |ΦᵀMΦ − I| = {:.2e} \
         over the retained modes",
        match modes.solver {
            EigenSolver::Sparse => "sparse shift-invert Lanczos",
            _ => "dense",
        },
        dofs,
        modes.dofs(),
        modes.rigid,
        modes.orthonormality
    );
    let _ = writeln!(
        text,
        "{:>5} {:>14} {:>14} {:>8} {:>10}",
        "mode", "ω (rad/s)", "f (Hz)", "ξ", "residual"
    );
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "mode",
        "omega_rad_s",
        "frequency_hz",
        "damping_ratio",
        "retained",
        "residual",
    ])?;
    for j in 0..modes.dofs() {
        let hz = modes.omega[j] / (2.0 * std::f64::consts::PI);
        let res = modes.residuals.get(j);
        let _ = writeln!(
            text,
            "{:>5} {:>14.6} {:>14.6} {:>8.5} {:>10}",
            j + 1,
            modes.omega[j],
            hz,
            modes.damping_ratio(j),
            res.map(|r| format!("{r:.2e}")).unwrap_or_default()
        );
        w.write_record([
            (j + 1).to_string(),
            num(modes.omega[j]),
            num(hz),
            num(modes.damping_ratio(j)),
            u8::from(j < modes.retained).to_string(),
            res.map(|&r| num(r)).unwrap_or_default(),
        ])?;
    }
    files.add("modes.csv", w.into_inner().map_err(|e| e.into_error())?);
    let json = serde_json::json!({
        "config": echo,
        "retained": modes.retained,
        "rigid_body_modes": modes.rigid,
        "omega_rad_s": modes.omega,
        "eigensolver": modes.solver,
        "residuals": modes.residuals,
        "mass_orthonormality": modes.orthonormality,
    });
    files.add("modes.json", serde_json::to_vec_pretty(&json)?);
    Ok((text, files))
}
