//! Engineering quantities of a vehicle's steady state, from the same periodic solution as γ:
//! the dynamic force along each primary spring and the shear stress in its coils, vertical
//! accelerations of the car body and the bogies, and ride comfort ([`crate::analysis::comfort`]).
//! Everything is a function of the outputs' responses at one point (the `outputs` of a
//! post-processed row, [`crate::jobs::frc::FrcRow`]) and the vehicle, so any job that yields rows (frequency response, running speed, maps, sweeps) can report it. SI units
//! throughout: N, Pa, m/s², Hz.
//!
//! **Spring force.** Link j of the chain of wheelset s (j = 0 at the wheelset, N at the bogie;
//! the static spring has the one link) is compressed by `Δ_j = u_j − u_{j+1}` (positive when
//! the spring shortens). Its linear stiffness is `K_pzn = (N+1) K_pz` (K_pz for the static
//! spring), and the cubic hardening acts across the half of the chain the link belongs to
//! (paper Eq. 3: elements wheelset–middle block and middle block–bogie, each `K_p3 Δ_half³`;
//! for the static spring `K_p3/8 · Δ³`). So the force through link j is
//! `F_j(t) = K_pzn Δ_j(t) + K_p3 Δ_half(j)(t)³`, the force the coil carries at that section.
//! Its Fourier coefficients up to H come from 4H + 1 samples per period, which is exact for
//! the cube of an H-harmonic signal (no aliasing onto harmonics ≤ H), as the harmonic
//! balance's own force is. Below the surge frequency the links carry nearly the same force;
//! at surge they differ, the largest usually at the ends.
//!
//! **Acceleration.** `ẍ` of the displacement coefficients: harmonic k scaled by −(kΩ)².

use crate::analysis::comfort;
use crate::harmonic::aft::evaluate_at;
use crate::harmonic::response::PeriodicResponse;
use crate::model::coil::{link_output_name, CoilSet};
use crate::model::vehicle::{middle_block, PrimaryModel, Vehicle};
use std::f64::consts::PI;

/// The points whose vertical acceleration is reported, as output names.
pub const ACCELERATION_POINTS: [&str; 5] = [
    "carbody",
    "carbody_pivot1",
    "carbody_pivot2",
    "bogie1",
    "bogie2",
];
/// The car-body points whose ride comfort is reported.
pub const COMFORT_POINTS: [&str; 3] = ["carbody", "carbody_pivot1", "carbody_pivot2"];

/// Where the engineering quantities find their inputs among a result's outputs.
#[derive(Debug, Clone)]
pub struct Layout {
    /// `links[s][j]`: index of the output of link j of spring s.
    links: [Vec<usize>; 4],
    accel: Vec<usize>,
    comfort: Vec<usize>,
    /// Link stiffness K_pzn (N/m).
    link_stiffness: f64,
    /// Cubic coefficient across each half (N/m³).
    cubic: f64,
    /// Links `0..=lower_end` form the lower half.
    lower_end: usize,
}

/// The force along one spring at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct SpringForce {
    /// Fourier coefficients of the force at each link (N), wheelset end first.
    pub links: Vec<PeriodicResponse>,
}

impl SpringForce {
    /// Harmonic-1 amplitude at the wheelset end (N).
    pub fn end_a1(&self) -> f64 {
        self.links[0].amplitude(1)
    }
    /// Largest harmonic-1 amplitude over the chain (N).
    pub fn a1(&self) -> f64 {
        self.links
            .iter()
            .map(|l| l.amplitude(1))
            .fold(0.0, f64::max)
    }
    /// Largest `|F(t)|` over the chain and the period (N).
    ///
    /// Links are taken in decreasing order of [`PeriodicResponse::peak_bound`], and a link whose
    /// bound cannot beat the best peak so far is not sampled: the result is the same maximum.
    pub fn max(&self) -> f64 {
        let mut order: Vec<(f64, &PeriodicResponse)> =
            self.links.iter().map(|l| (l.peak_bound(), l)).collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut best = 0.0f64;
        for (bound, link) in order {
            if bound.is_finite() && bound <= best {
                break;
            }
            best = best.max(link.max_abs());
        }
        best
    }
}

/// All engineering quantities of one row.
#[derive(Debug, Clone, PartialEq)]
pub struct RowQuantities {
    /// Per wheelset's spring, 1–4.
    pub springs: Vec<SpringForce>,
    /// Accelerations (m/s²) of [`ACCELERATION_POINTS`], as periodic responses.
    pub accelerations: Vec<PeriodicResponse>,
    /// Sperling's Wz of [`COMFORT_POINTS`].
    pub wz: Vec<f64>,
    /// Wb-weighted rms (m/s²) of [`COMFORT_POINTS`].
    pub wb_rms: Vec<f64>,
}

fn find(names: &[String], name: &str) -> Option<usize> {
    names.iter().position(|n| n == name)
}

impl Layout {
    /// The layout for a vehicle's outputs, or `None` when the result lacks them (a result not
    /// made from this vehicle).
    pub fn new(vehicle: &Vehicle, names: &[String]) -> Option<Self> {
        let d = &vehicle.dofs;
        let nlinks = d.blocks + 1;
        let mut links: [Vec<usize>; 4] = Default::default();
        for (s, l) in links.iter_mut().enumerate() {
            for j in 0..nlinks {
                l.push(find(names, &link_output_name(s + 1, j))?);
            }
        }
        let accel = ACCELERATION_POINTS
            .iter()
            .map(|n| find(names, n))
            .collect::<Option<Vec<_>>>()?;
        let comfort = COMFORT_POINTS
            .iter()
            .map(|n| find(names, n))
            .collect::<Option<Vec<_>>>()?;
        let kpz = vehicle.params.primary.stiffness;
        let (link_stiffness, cubic, lower_end) = match vehicle.params.primary.model {
            PrimaryModel::Dispersed => (
                nlinks as f64 * kpz,
                vehicle.derived.cubic,
                middle_block(d.blocks),
            ),
            PrimaryModel::Static => (kpz, vehicle.derived.cubic / 8.0, 0),
        };
        Some(Self {
            links,
            accel,
            comfort,
            link_stiffness,
            cubic,
            lower_end,
        })
    }

    /// The force along spring `s` (0-based) at one point, from the responses of the outputs
    /// there (in the order of the model's outputs).
    pub fn spring_force(&self, outputs: &[PeriodicResponse], s: usize) -> SpringForce {
        let idx = &self.links[s];
        let nc = outputs[idx[0]].coefficients.len();
        let h = (nc - 1) / 2;
        let halves = [(0, self.lower_end + 1), (self.lower_end + 1, idx.len())];
        let cubic_of_half: Vec<Vec<f64>> = halves
            .iter()
            .map(|&(a, b)| {
                let mut q = vec![0.0; nc];
                for &o in &idx[a..b] {
                    for (qi, c) in q.iter_mut().zip(&outputs[o].coefficients) {
                        *qi += c;
                    }
                }
                cube_coefficients(&q, h, self.cubic)
            })
            .collect();
        let links = idx
            .iter()
            .enumerate()
            .map(|(j, &o)| {
                let half = usize::from(j > self.lower_end);
                let coefficients = outputs[o]
                    .coefficients
                    .iter()
                    .zip(&cubic_of_half[half])
                    .map(|(&d, &f)| self.link_stiffness * d + f)
                    .collect();
                PeriodicResponse {
                    coefficients,
                    omega: outputs[o].omega,
                }
            })
            .collect();
        SpringForce { links }
    }

    /// Every quantity at one point, from the responses of the outputs there.
    pub fn quantities(&self, outputs: &[PeriodicResponse]) -> RowQuantities {
        let springs = (0..4).map(|s| self.spring_force(outputs, s)).collect();
        let accelerations: Vec<PeriodicResponse> = self
            .accel
            .iter()
            .map(|&o| acceleration(&outputs[o]))
            .collect();
        let (mut wz, mut wb) = (Vec::new(), Vec::new());
        for &o in &self.comfort {
            let a = acceleration(&outputs[o]);
            let hs = harmonics_hz(&a);
            wz.push(comfort::sperling(&hs));
            wb.push(comfort::wb_rms(&hs));
        }
        RowQuantities {
            springs,
            accelerations,
            wz,
            wb_rms: wb,
        }
    }
}

/// `(f_k in Hz, amplitude)` of harmonics 1..=H of a response.
pub fn harmonics_hz(r: &PeriodicResponse) -> Vec<(f64, f64)> {
    (1..=r.harmonics())
        .map(|k| (k as f64 * r.omega / (2.0 * PI), r.amplitude(k)))
        .collect()
}

/// The acceleration of a displacement response: harmonic k times −(kΩ)², mean zero (m/s²
/// for a response in m).
pub fn acceleration(x: &PeriodicResponse) -> PeriodicResponse {
    let mut c = vec![0.0; x.coefficients.len()];
    for k in 1..=x.harmonics() {
        let w2 = (k as f64 * x.omega).powi(2);
        c[2 * k - 1] = -w2 * x.coefficients[2 * k - 1];
        c[2 * k] = -w2 * x.coefficients[2 * k];
    }
    PeriodicResponse {
        coefficients: c,
        omega: x.omega,
    }
}

/// Fourier coefficients 0..=H of `c · q(τ)³`, from 4H + 1 samples (exact: the cube of an
/// H-harmonic signal has harmonics up to 3H, which alias only above H with this count).
pub fn cube_coefficients(q: &[f64], h: usize, c: f64) -> Vec<f64> {
    let mut out = vec![0.0; 2 * h + 1];
    if c == 0.0 {
        return out;
    }
    let m = 4 * h + 1;
    for i in 0..m {
        let tau = 2.0 * PI * i as f64 / m as f64;
        let v = c * evaluate_at(q, tau).powi(3);
        out[0] += v / m as f64;
        for k in 1..=h {
            let (s, co) = (k as f64 * tau).sin_cos();
            out[2 * k - 1] += 2.0 * v * co / m as f64;
            out[2 * k] += 2.0 * v * s / m as f64;
        }
    }
    out
}

/// The largest static force in a primary spring (N): at its wheelset end,
/// `(M_c/4 + M_b/2 + m_s) g` (the mass of the chain above that end included).
pub fn static_force(v: &Vehicle) -> f64 {
    let p = &v.params;
    (p.body.mass / 4.0 + p.bogie.mass / 2.0 + v.derived.spring_mass) * p.gravity
}

/// Coil quantities of one row, from its spring forces.
#[derive(Debug, Clone, PartialEq)]
pub struct CoilRow {
    /// `[spring][kind]`: largest |F(t)| over the chain and the period in one coil (N).
    pub coil_force: Vec<Vec<f64>>,
    /// `[spring][kind]`: the shear-stress amplitude there (Pa).
    pub stress: Vec<Vec<f64>>,
    /// Largest stress amplitude over springs and kinds (Pa).
    pub max_stress: f64,
    /// `max_stress / allowable_stress`, when given.
    pub ratio: Option<f64>,
    /// Whether static + dynamic stress exceeds `stress_limit`, when given.
    pub over_limit: Option<bool>,
}

/// The coil quantities of a row.
pub fn coil_row(q: &RowQuantities, coils: &CoilSet, static_f: f64) -> CoilRow {
    let mut coil_force = Vec::new();
    let mut stress = Vec::new();
    for s in &q.springs {
        let f = s.max();
        coil_force.push((0..coils.kinds.len()).map(|i| coils.share(i) * f).collect());
        stress.push(
            (0..coils.kinds.len())
                .map(|i| coils.stress(i, f))
                .collect::<Vec<_>>(),
        );
    }
    let max_stress = stress.iter().flatten().cloned().fold(0.0, f64::max);
    // Static + dynamic: the largest static stress of any kind plus the largest dynamic one of
    // the same kind (the force shares are fixed, so the most stressed kind is the same).
    let over_limit = coils.stress_limit.map(|lim| {
        (0..coils.kinds.len()).any(|i| {
            let dynamic = stress.iter().map(|s: &Vec<f64>| s[i]).fold(0.0, f64::max);
            coils.stress(i, static_f) + dynamic > lim
        })
    });
    CoilRow {
        coil_force,
        stress,
        max_stress,
        ratio: coils.allowable_stress.map(|a| max_stress / a),
        over_limit,
    }
}

/// The headers of the engineering columns ([`crate::output::engineering::columns`]), in order, for a vehicle and H harmonics.
pub fn headers(v: &Vehicle, harmonics: usize) -> Vec<String> {
    let mut out = Vec::new();
    for n in 1..=4 {
        for k in ["force_end_a1", "force_a1", "force_max"] {
            out.push(format!("spring{n}_{k}"));
        }
    }
    if let Some(coils) = &v.derived.coil {
        for s in 1..=4 {
            for i in 1..=coils.kinds.len() {
                out.push(format!("spring{s}_coil{i}_force_max"));
                out.push(format!("spring{s}_coil{i}_stress"));
            }
        }
        out.push("coil_stress".into());
        if coils.allowable_stress.is_some() {
            out.push("coil_stress_ratio".into());
        }
        if coils.stress_limit.is_some() {
            out.push("coil_over_limit".into());
        }
    }
    for name in ACCELERATION_POINTS {
        for k in 1..=harmonics {
            out.push(format!("{name}_acc_a{k}"));
        }
        out.push(format!("{name}_acc_max"));
    }
    for name in COMFORT_POINTS {
        out.push(format!("{name}_wz"));
        out.push(format!("{name}_awb_rms"));
    }
    out
}

/// The value of the column `header` (see [`headers`]) at one row, from the row's quantities
/// and, with the coil geometry, its coil quantities; `None` for a header that is not a
/// column (or a coil column without the geometry).
pub fn quantity(header: &str, q: &RowQuantities, coil: Option<&CoilRow>) -> Option<f64> {
    let spring = || -> Option<(usize, &str)> {
        let (n, tail) = header.strip_prefix("spring")?.split_once('_')?;
        let s: usize = n.parse().ok()?;
        (1..=q.springs.len()).contains(&s).then_some((s - 1, tail))
    };
    if let Some((s, tail)) = spring() {
        let f = &q.springs[s];
        return match tail {
            "force_end_a1" => Some(f.end_a1()),
            "force_a1" => Some(f.a1()),
            "force_max" => Some(f.max()),
            t => {
                let (i, what) = t.strip_prefix("coil")?.split_once('_')?;
                let i: usize = i.parse().ok()?;
                let c = coil?;
                let i = i.checked_sub(1).filter(|&i| i < c.stress[s].len())?;
                match what {
                    "force_max" => Some(c.coil_force[s][i]),
                    "stress" => Some(c.stress[s][i]),
                    _ => None,
                }
            }
        };
    }
    match header {
        "coil_stress" => return coil.map(|c| c.max_stress),
        "coil_stress_ratio" => return coil.and_then(|c| c.ratio),
        "coil_over_limit" => {
            return coil
                .and_then(|c| c.over_limit)
                .map(|o| f64::from(u8::from(o)))
        }
        _ => {}
    }
    for (p, name) in ACCELERATION_POINTS.iter().enumerate() {
        if let Some(t) = header
            .strip_prefix(name)
            .and_then(|t| t.strip_prefix("_acc_"))
        {
            let a = &q.accelerations[p];
            if t == "max" {
                return Some(a.max_abs());
            }
            let k: usize = t.strip_prefix('a')?.parse().ok()?;
            return (1..=a.harmonics()).contains(&k).then(|| a.amplitude(k));
        }
    }
    for (p, name) in COMFORT_POINTS.iter().enumerate() {
        match header.strip_prefix(name) {
            Some("_wz") => return Some(q.wz[p]),
            Some("_awb_rms") => return Some(q.wb_rms[p]),
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// cos³τ = (3 cos τ + cos 3τ)/4: the cube's coefficients by hand, with H = 3.
    #[test]
    fn cube_of_a_cosine() {
        let q = vec![0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let f = cube_coefficients(&q, 3, 0.5);
        // 0.5·8·cos³ = 4·(3 cos τ + cos 3τ)/4 = 3 cos τ + cos 3τ.
        let want = [0.0, 3.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        for (a, b) in f.iter().zip(want) {
            assert!((a - b).abs() < 1e-13, "{f:?}");
        }
    }

    /// ẍ of x = 0.2 + 0.01 cos(Ωt) + 0.003 sin(2Ωt): −Ω²·0.01 cos, −4Ω²·0.003 sin, no mean.
    #[test]
    fn acceleration_of_harmonics() {
        let x = PeriodicResponse {
            coefficients: vec![0.2, 0.01, 0.0, 0.0, 0.003],
            omega: 10.0,
        };
        let a = acceleration(&x);
        let want = [0.0, -1.0, 0.0, 0.0, -1.2];
        for (g, w) in a.coefficients.iter().zip(want) {
            assert!((g - w).abs() < 1e-15, "{:?}", a.coefficients);
        }
    }
}
