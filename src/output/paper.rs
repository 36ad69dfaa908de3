//! Files of `railvib paper`: `figNN.csv`, `figNN.svg`, `figNN.png` for Figs 3–10 and
//! `summary.json`.

use super::frc::{add_plots, num};
use super::plot::{Figure, Markers, PlotError};
use super::FileSet;
use crate::jobs::paper::{gamma_points, summary, PaperFigure};

/// The plot of one regenerated figure, in the paper's axes.
pub fn figure(f: &PaperFigure) -> Figure {
    let mut series = Vec::new();
    let mut folds = Vec::new();
    // Branch points and other bifurcations (with --stability), one marker set per kind.
    let mut bifurcations: Vec<Markers> = Vec::new();
    for (i, c) in f.curves.iter().enumerate() {
        let v = &c.job.vehicle;
        let oi = c
            .result
            .output_names
            .iter()
            .position(|n| n == f.spec.output)
            .expect("vehicle output");
        let map = |r: &crate::jobs::frc::FrcRow| {
            (
                r.omega / v.derived.omega_c3,
                r.outputs[oi].amplitude(1) / v.derived.x0,
            )
        };
        for b in &c.result.branches {
            for run in c.runs(&b.rows) {
                let (s, fo) = super::frc::branch_series(run, map, &c.spec.label, i);
                series.extend(s);
                folds.extend(fo);
            }
        }
        let (lo, hi) = c.window;
        for mut m in super::frc::bifurcation_markers(&c.result, map) {
            m.points.retain(|p| p.0 >= lo && p.0 <= hi);
            match bifurcations.iter_mut().find(|x| x.label == m.label) {
                Some(x) => x.points.extend(m.points),
                None => bifurcations.push(m),
            }
        }
    }
    let ylabel = if f.spec.output == "carbody" {
        "γ_c = |z_c| / x0"
    } else {
        "γ_b = |z_b| / x0"
    };
    Figure {
        title: f.spec.title.clone(),
        x_label: "ω / ω_c3".into(),
        y_label: ylabel.into(),
        series,
        markers: std::iter::once(Markers::folds(folds))
            .chain(bifurcations)
            .collect(),
        x_range: Some(f.spec.range),
        y_range: None,
        log_y: f.spec.log_y,
    }
}

/// `figNN.csv`: curve, branch, ω/ω_c3, γ, fold.
pub fn figure_csv(f: &PaperFigure) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let g = if f.spec.output == "carbody" {
        "gamma_c"
    } else {
        "gamma_b"
    };
    w.write_record(["curve", "branch", "omega_norm", g, "fold"])
        .expect("writing to memory");
    for c in &f.curves {
        for (b, wn, gv, fold) in gamma_points(c, f.spec.output) {
            w.write_record([
                c.spec.label.clone(),
                b.to_string(),
                num(wn),
                num(gv),
                u8::from(fold).to_string(),
            ])
            .expect("writing to memory");
        }
    }
    w.into_inner().expect("flushing to memory")
}

/// Every file of the reproduction.
pub fn files(figs: &[PaperFigure], wall_time: f64) -> Result<FileSet, PlotError> {
    let mut files = FileSet::new();
    for f in figs {
        let stem = format!("fig{:02}", f.spec.number);
        files.add(format!("{stem}.csv"), figure_csv(f));
        add_plots(&mut files, &stem, &[figure(f)])?;
    }
    let mut s = serde_json::to_value(summary(figs)).expect("JSON of plain data");
    s["wall_time_s"] = serde_json::json!(wall_time);
    s["railvib_version"] = serde_json::json!(env!("CARGO_PKG_VERSION"));
    let mut js = serde_json::to_vec_pretty(&s).expect("JSON of plain data");
    js.push(b'\n');
    files.add("summary.json", js);
    Ok(files)
}
