//! The primary coil spring from its geometry (`[vehicle.primary.coil]`, docs/design.md §7).
//!
//! A round-wire helical compression spring of wire diameter d, mean coil diameter D and n_a
//! active coils, of a material with shear modulus G and density ρ, has
//! - the axial stiffness `k = G d⁴ / (8 D³ n_a)` (N/m);
//! - the active mass `m = ρ · (π d²/4) · (π D n_a)` (kg), the wire of the active coils;
//! - the first surge frequency with both ends fixed, `f₁ = ½ √(k/m)` (Hz), i.e. the
//!   fixed–fixed rod's `ω₁ = π √(k/m)`;
//! - the spring index `C = D/d` and the Wahl factor `K_W = (4C − 1)/(4C − 4) + 0.615/C`, so
//!   that an axial force F gives the largest shear stress `τ = K_W · 8 F D / (π d³)` (Pa) at the
//!   inside of the coil.
//!
//! (Wahl, *Mechanical Springs*, 2nd ed., McGraw-Hill 1963, ch. 2–3 and ch. 25; the same
//! formulas are in EN 13906-1:2013 §4 and in Shigley's *Mechanical Engineering Design*, §10-2,
//! §10-3 and §10-13.)
//!
//! The coils of one wheelset act in parallel (for example 2 axle boxes × 2 nested coils): the
//! wheelset's primary spring of the model has
//! `K_pz = Σ_i c_i k_i` and `m_s = Σ_i c_i m_i`, with c_i coils of kind i. Its dispersed chain
//! then has the surge frequency `ω̄ = 2 √(K_pzn/m_sn) sin(π/(2(N+1)))` of these K_pz and m_s,
//! which is the coils' own `π √(k_i/m_i)` when they are alike (and within the chain's
//! discretisation error of it, 0.99 × for N = 50), and one equivalent surge frequency when
//! they are not. A wheelset's force F splits over its coils as their stiffness:
//! `F_i = F · k_i / K_pz`.
//!
//! Steel defaults: G = 79.2 GPa, from `G = E / (2 (1 + ν))` with E = 206 GPa and ν = 0.3
//! (EN 13906-1:2013 Table 2 lists E = 206 000 N/mm² for spring steels; the shear moduli
//! tabulated there and in Shigley Table 10-5 lie between 77 and 82 GPa); ρ = 7 850 kg/m³, the
//! density of carbon and low-alloy steel (EN 10089 spring steels).

use super::vehicle::{DofMap, VehicleError, VehicleParams, VehicleProblem};
use super::Output;
use crate::structure::system::SparseVector;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Default shear modulus of spring steel (Pa): E/(2(1+ν)) with E = 206 GPa, ν = 0.3.
pub const STEEL_SHEAR_MODULUS: f64 = 206.0e9 / 2.6;
/// Default density of spring steel (kg/m³).
pub const STEEL_DENSITY: f64 = 7850.0;
/// Largest relative difference allowed between a given K_pz and the coils' (1 %).
pub const STIFFNESS_TOLERANCE: f64 = 0.01;
/// Fewest active coils n_a: the helical-spring law k = G d⁴/(8 D³ n_a) holds for a helix of at
/// least one turn; below, the wire is a curved bar, not a coil.
pub const MIN_ACTIVE_COILS: f64 = 1.0;
/// Most active coils n_a: a primary coil of 100 turns is metres long at solid length (n_a·d
/// with d ≥ 10 mm), beyond any bogie's space (about 0.3 m).
pub const MAX_ACTIVE_COILS: f64 = 100.0;

/// Most coils of one kind per wheelset.
pub const MAX_COUNT: usize = 64;
/// Most kinds of coil in `[[vehicle.primary.coil.coils]]`.
pub const MAX_KINDS: usize = 8;

fn default_count() -> usize {
    1
}

/// One kind of coil, of which `count` act in parallel on each wheelset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoilGeometry {
    /// Wire diameter d (m).
    pub wire_diameter: f64,
    /// Mean coil diameter D (m).
    pub mean_diameter: f64,
    /// Active coils n_a.
    pub active_coils: f64,
    /// Coils of this kind per wheelset. Default 1.
    #[serde(default = "default_count")]
    pub count: usize,
    /// Shear modulus G (Pa); default the section's.
    #[serde(default)]
    pub shear_modulus: Option<f64>,
    /// Density ρ (kg/m³); default the section's.
    #[serde(default)]
    pub density: Option<f64>,
    /// Free (unloaded) length L₀ (m), optional: with it the validity flag `coil_solid` says
    /// where this coil reaches its solid length (see [`CoilDerived::solid_length`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free_length: Option<f64>,
}

/// `[vehicle.primary.coil]`: either one geometry (`wire_diameter`, `mean_diameter`,
/// `active_coils`, `count`) or a list `[[vehicle.primary.coil.coils]]` of each kind of coil.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoilParams {
    /// Wire diameter d (m), for a single kind of coil.
    #[serde(default)]
    pub wire_diameter: Option<f64>,
    /// Mean coil diameter D (m), for a single kind of coil.
    #[serde(default)]
    pub mean_diameter: Option<f64>,
    /// Active coils n_a, for a single kind of coil.
    #[serde(default)]
    pub active_coils: Option<f64>,
    /// Coils in parallel per wheelset, for a single kind of coil. Default 4 (2 axle boxes ×
    /// 2 coils).
    #[serde(default)]
    pub count: Option<usize>,
    /// Free (unloaded) length L₀ (m) for a single kind of coil, optional (see
    /// [`CoilGeometry::free_length`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free_length: Option<f64>,
    /// Each kind of coil, instead of the single geometry above.
    #[serde(default)]
    pub coils: Vec<CoilGeometry>,
    /// Shear modulus G (Pa). Default 79.2 GPa (see the module docs).
    #[serde(default = "default_shear")]
    pub shear_modulus: f64,
    /// Density ρ (kg/m³). Default 7 850.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Allowable shear-stress amplitude (Pa), for the ratio `stress / allowable_stress`.
    #[serde(default)]
    pub allowable_stress: Option<f64>,
    /// Limit on the static plus dynamic shear stress (Pa).
    #[serde(default)]
    pub stress_limit: Option<f64>,
}

fn default_shear() -> f64 {
    STEEL_SHEAR_MODULUS
}
fn default_density() -> f64 {
    STEEL_DENSITY
}

/// Default number of coils per wheelset for the single geometry.
pub const DEFAULT_COUNT: usize = 4;

/// What one kind of coil gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoilDerived {
    /// Wire diameter d (m).
    pub wire_diameter: f64,
    /// Mean coil diameter D (m).
    pub mean_diameter: f64,
    /// Active coils n_a (> 0).
    pub active_coils: f64,
    /// Coils of this kind in parallel per wheelset, c_i.
    pub count: usize,
    /// Shear modulus G (Pa) used.
    pub shear_modulus: f64,
    /// Density ρ (kg/m³) used.
    pub density: f64,
    /// k = G d⁴/(8 D³ n_a) (N/m), one coil.
    pub stiffness: f64,
    /// m = ρ π² d² D n_a / 4 (kg), one coil's active wire.
    pub mass: f64,
    /// f₁ = ½ √(k/m) (Hz), one coil's first fixed–fixed surge frequency.
    pub surge_hz: f64,
    /// C = D/d.
    pub index: f64,
    /// K_W = (4C − 1)/(4C − 4) + 0.615/C.
    pub wahl: f64,
    /// τ per newton of axial force on this coil: K_W · 8 D/(π d³) (Pa/N).
    pub stress_per_newton: f64,
    /// Solid length L_c = (n_a + 2)·d (m): the coil closed, with one inactive (closed and
    /// ground) turn at each end (EN 13906-1:2013 §9.2, L_c ≤ n_t·d with n_t = n_a + 2 total
    /// turns; Shigley Table 10-1, squared and ground ends).
    pub solid_length: f64,
    /// Free length L₀ (m), when given.
    pub free_length: Option<f64>,
}

/// The coils of one wheelset together.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoilSet {
    /// Each kind of coil, as derived.
    pub kinds: Vec<CoilDerived>,
    /// K_pz = Σ c_i k_i (N/m).
    pub stiffness: f64,
    /// m_s = Σ c_i m_i (kg).
    pub mass: f64,
    /// Allowable shear-stress amplitude (Pa), from `[vehicle.primary.coil]`.
    pub allowable_stress: Option<f64>,
    /// Limit on the static plus dynamic shear stress (Pa), from `[vehicle.primary.coil]`.
    pub stress_limit: Option<f64>,
}

fn check(key: &str, v: f64, unit: &'static str) -> Result<(), VehicleError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(VehicleError::new(
            format!("primary.coil.{key}"),
            VehicleProblem::NotPositive {
                value: v,
                quantity: "value",
                unit,
            },
        ))
    }
}

/// One coil's quantities (see the module docs); errors name the key under `primary.coil`.
pub fn derive(
    prefix: &str,
    d: f64,
    dm: f64,
    na: f64,
    count: usize,
    g: f64,
    rho: f64,
) -> Result<CoilDerived, VehicleError> {
    check(&format!("{prefix}wire_diameter"), d, "m")?;
    check(&format!("{prefix}mean_diameter"), dm, "m")?;
    check(&format!("{prefix}active_coils"), na, "")?;
    if !(MIN_ACTIVE_COILS..=MAX_ACTIVE_COILS).contains(&na) {
        return Err(VehicleError::new(
            format!("primary.coil.{prefix}active_coils"),
            VehicleProblem::Implausible {
                value: na,
                min: MIN_ACTIVE_COILS,
                max: MAX_ACTIVE_COILS,
                unit: "",
                reason: "the helical-spring law needs a helix of at least one turn, and 100 \
                         turns of a primary coil are metres long",
            },
        ));
    }
    check(&format!("{prefix}shear_modulus"), g, "Pa")?;
    check(&format!("{prefix}density"), rho, "kg/m³")?;
    if count == 0 || count > MAX_COUNT {
        return Err(VehicleError::new(
            format!("primary.coil.{prefix}count"),
            VehicleProblem::CountOutOfRange {
                value: count,
                min: 1,
                max: MAX_COUNT,
                unit: "coils per wheelset",
            },
        ));
    }
    let c = dm / d;
    if c <= 1.0 {
        return Err(VehicleError::new(
            format!("primary.coil.{prefix}mean_diameter"),
            VehicleProblem::SpringIndex {
                mean_diameter: dm,
                wire_diameter: d,
            },
        ));
    }
    let stiffness = g * d.powi(4) / (8.0 * dm.powi(3) * na);
    let mass = rho * PI * PI * d * d * dm * na / 4.0;
    let wahl = wahl_factor(c);
    Ok(CoilDerived {
        wire_diameter: d,
        mean_diameter: dm,
        active_coils: na,
        count,
        shear_modulus: g,
        density: rho,
        stiffness,
        mass,
        surge_hz: 0.5 * (stiffness / mass).sqrt(),
        index: c,
        wahl,
        stress_per_newton: wahl * 8.0 * dm / (PI * d.powi(3)),
        solid_length: (na + 2.0) * d,
        free_length: None,
    })
}

/// A free length, checked finite and > 0 (its room above the solid length is checked against
/// the static compression when the vehicle is built, [`CoilSet::check_free_lengths`]).
fn free_length(key: &str, v: Option<f64>) -> Result<Option<f64>, VehicleError> {
    if let Some(l) = v {
        check(key, l, "m")?;
    }
    Ok(v)
}

/// The Wahl factor `K_W = (4C − 1)/(4C − 4) + 0.615/C` of spring index C = D/d.
pub fn wahl_factor(c: f64) -> f64 {
    (4.0 * c - 1.0) / (4.0 * c - 4.0) + 0.615 / c
}

impl CoilParams {
    /// The coils of one wheelset; errors name the key and the allowed range.
    pub fn resolve(&self) -> Result<CoilSet, VehicleError> {
        let single = [self.wire_diameter, self.mean_diameter, self.active_coils];
        let given = single.iter().filter(|v| v.is_some()).count();
        let kinds = if self.coils.is_empty() {
            if given != 3 {
                return Err(VehicleError::new(
                    "primary.coil",
                    VehicleProblem::IncompleteCoil { given },
                ));
            }
            let mut k = derive(
                "",
                self.wire_diameter.unwrap_or_default(),
                self.mean_diameter.unwrap_or_default(),
                self.active_coils.unwrap_or_default(),
                self.count.unwrap_or(DEFAULT_COUNT),
                self.shear_modulus,
                self.density,
            )?;
            k.free_length = free_length("free_length", self.free_length)?;
            vec![k]
        } else {
            if given > 0 || self.count.is_some() || self.free_length.is_some() {
                return Err(VehicleError::new(
                    "primary.coil",
                    VehicleProblem::Exclusive {
                        one: "the single geometry (wire_diameter, mean_diameter, active_coils, \
                              count)",
                        other: "the list coils",
                    },
                ));
            }
            if self.coils.len() > MAX_KINDS {
                return Err(VehicleError::new(
                    "primary.coil.coils",
                    VehicleProblem::ListLength {
                        len: self.coils.len(),
                        min: 1,
                        max: MAX_KINDS,
                        items: "kinds of coil",
                    },
                ));
            }
            self.coils
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let mut k = derive(
                        &format!("coils[{i}]."),
                        c.wire_diameter,
                        c.mean_diameter,
                        c.active_coils,
                        c.count,
                        c.shear_modulus.unwrap_or(self.shear_modulus),
                        c.density.unwrap_or(self.density),
                    )?;
                    k.free_length = free_length(&format!("coils[{i}].free_length"), c.free_length)?;
                    Ok(k)
                })
                .collect::<Result<Vec<_>, _>>()?
        };
        for (key, v) in [
            ("allowable_stress", self.allowable_stress),
            ("stress_limit", self.stress_limit),
        ] {
            if let Some(v) = v {
                check(key, v, "Pa")?;
            }
        }
        let stiffness = kinds.iter().map(|k| k.count as f64 * k.stiffness).sum();
        let mass = kinds.iter().map(|k| k.count as f64 * k.mass).sum();
        Ok(CoilSet {
            kinds,
            stiffness,
            mass,
            allowable_stress: self.allowable_stress,
            stress_limit: self.stress_limit,
        })
    }
}

impl CoilSet {
    /// The share `k_i / K_pz` of a wheelset's force that one coil of kind `i` carries.
    pub fn share(&self, i: usize) -> f64 {
        self.kinds[i].stiffness / self.stiffness
    }

    /// Shear stress (Pa) in a coil of kind `i` when its wheelset's spring carries `force` (N).
    pub fn stress(&self, i: usize, force: f64) -> f64 {
        self.kinds[i].stress_per_newton * self.share(i) * force
    }

    /// The travel (m) from the free length to the solid length of the shortest coil,
    /// `min_i (L₀,i − L_c,i)` over the kinds whose free length is given; `None` when none is.
    /// The coils of a wheelset compress alike (they act in parallel), so the wheelset's spring
    /// goes solid when its compression `x0 + Δ(t)` reaches this.
    pub fn solid_travel(&self) -> Option<f64> {
        self.kinds
            .iter()
            .filter_map(|k| k.free_length.map(|l| l - k.solid_length))
            .reduce(f64::min)
    }

    /// Checks that every coil with a free length has room for the static compression `x0`
    /// (m) above its solid length; the error names the key under `primary.coil`.
    pub fn check_free_lengths(&self, x0: f64, single: bool) -> Result<(), VehicleError> {
        for (i, k) in self.kinds.iter().enumerate() {
            if let Some(l) = k.free_length {
                if l <= k.solid_length + x0 || l.is_nan() {
                    let key = if single {
                        "primary.coil.free_length".to_string()
                    } else {
                        format!("primary.coil.coils[{i}].free_length")
                    };
                    return Err(VehicleError::new(
                        key,
                        VehicleProblem::CoilTooShort {
                            value: l,
                            solid_length: k.solid_length,
                            static_compression: x0,
                        },
                    ));
                }
            }
        }
        Ok(())
    }

    /// The error for a given K_pz that differs from the coils' by more than 1 %.
    pub fn check_stiffness(&self, given: f64) -> Result<(), VehicleError> {
        let rel = (given - self.stiffness).abs() / self.stiffness;
        if rel > STIFFNESS_TOLERANCE {
            return Err(VehicleError::new(
                "primary.stiffness",
                VehicleProblem::CoilStiffness {
                    given,
                    coils: self.stiffness,
                    tolerance: STIFFNESS_TOLERANCE,
                },
            ));
        }
        Ok(())
    }

    /// Lines for `railvib modes`: each kind of coil, and how K_pz and m_s follow.
    pub fn describe(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (i, k) in self.kinds.iter().enumerate() {
            out.push(format!(
                "coil {}: {} × d = {:.1} mm, D = {:.1} mm, n_a = {}, G = {:.1} GPa, ρ = {} kg/m³ → k = {:.4e} N/m, m = {:.3} kg, f₁ = ½√(k/m) = {:.2} Hz, C = {:.3}, K_W = {:.4}",
                i + 1,
                k.count,
                k.wire_diameter * 1e3,
                k.mean_diameter * 1e3,
                k.active_coils,
                k.shear_modulus * 1e-9,
                k.density,
                k.stiffness,
                k.mass,
                k.surge_hz,
                k.index,
                k.wahl
            ));
        }
        out.push(format!(
            "per wheelset: K_pz = Σ count·k = {:.4e} N/m, m_s = Σ count·m = {:.3} kg, ½√(K_pz/m_s) = {:.2} Hz",
            self.stiffness,
            self.mass,
            0.5 * (self.stiffness / self.mass).sqrt()
        ));
        out
    }
}

/// The parameters with K_pz set from the coils, and the coils, when `[vehicle.primary.coil]`
/// is given; `None` otherwise.
pub fn resolve_into(p: &VehicleParams) -> Result<Option<(VehicleParams, CoilSet)>, VehicleError> {
    let Some(c) = &p.primary.coil else {
        return Ok(None);
    };
    let set = c.resolve()?;
    let mut q = p.clone();
    q.primary.stiffness = set.stiffness;
    Ok(Some((q, set)))
}

/// Name of the internal output that is the deflection of link `j` (0-based from the wheelset)
/// of the primary spring of wheelset `s` (1-based).
pub fn link_output_name(s: usize, j: usize) -> String {
    format!("{}spring{s}_link{j}", super::INTERNAL_PREFIX)
}

/// The outputs the engineering quantities need beyond the vehicle's own: the car-body
/// deflection above each pivot (`carbody_pivot1`, `carbody_pivot2`, with `pivots` the
/// car-body weights there), the rear bogie's bounce (`bogie2`), and, internal, the
/// compression `u_j − u_{j+1}` of every link of every primary spring (chain nodes from the
/// wheelset, node 0, to the bogie point, node N+1; for the static spring its one link).
pub fn engineering_outputs(d: &DofMap, pivots: [Vec<(usize, f64)>; 2], lw: f64) -> Vec<Output> {
    let n = d.total;
    let mut out = vec![
        Output {
            name: "carbody_pivot1".into(),
            weights: SparseVector::new(n, pivots[0].iter().copied()),
        },
        Output {
            name: "carbody_pivot2".into(),
            weights: SparseVector::new(n, pivots[1].iter().copied()),
        },
        Output {
            name: "bogie2".into(),
            weights: SparseVector::unit(n, d.bogie[1][0]),
        },
    ];
    for s in 0..4 {
        let g = s / 2;
        let arm = if s % 2 == 0 { -lw } else { lw };
        let mut nodes: Vec<Vec<(usize, f64)>> = vec![vec![(d.wheelset[s], 1.0)]];
        nodes.extend((0..d.blocks).map(|j| vec![(d.spring_start[s] + j, 1.0)]));
        nodes.push(vec![(d.bogie[g][0], 1.0), (d.bogie[g][1], arm)]);
        for (j, pair) in nodes.windows(2).enumerate() {
            let mut w = pair[0].clone();
            w.extend(pair[1].iter().map(|&(i, v)| (i, -v)));
            out.push(Output {
                name: link_output_name(s + 1, j),
                weights: SparseVector::new(n, w),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand computation for d = 40 mm, D = 200 mm, n_a = 5, G = 80 GPa, ρ = 8000 kg/m³:
    /// k = 80e9·0.04⁴/(8·0.2³·5) = 80e9·2.56e-6/0.32 = 6.4e5 N/m;
    /// m = 8000·π²·0.0016·0.2·5/4 = 3.2 π² kg = 31.5827 kg;
    /// f₁ = ½√(6.4e5/31.5827) = 71.176 Hz; C = 5, K_W = 19/16 + 0.123 = 1.310.
    #[test]
    fn one_coil_by_hand() {
        let c = derive("", 0.04, 0.2, 5.0, 2, 80e9, 8000.0).unwrap();
        let tol = 1e-13;
        assert!((c.stiffness / 6.4e5 - 1.0).abs() < tol);
        assert!((c.mass / (3.2 * PI * PI) - 1.0).abs() < tol);
        assert!((c.surge_hz / (0.5 * (6.4e5 / (3.2 * PI * PI)).sqrt()) - 1.0).abs() < tol);
        assert!((c.wahl - (19.0 / 16.0 + 0.123)).abs() < tol);
        // τ = K_W·8FD/(πd³) for F = 1 N: 1.310·1.6/(π·6.4e-5) Pa.
        let tau = 1.310_5 * 8.0 * 0.2 / (PI * 0.04f64.powi(3));
        assert!((c.stress_per_newton / tau - 1.0).abs() < tol);
    }

    /// Two kinds in parallel: K_pz and m_s add; the force splits by stiffness; a given K_pz
    /// 1.5 % off is refused with both values, 0.5 % off is accepted.
    #[test]
    fn nested_coils_add_and_split() {
        let p = CoilParams {
            wire_diameter: None,
            mean_diameter: None,
            active_coils: None,
            count: None,
            free_length: None,
            coils: vec![
                CoilGeometry {
                    wire_diameter: 0.04,
                    mean_diameter: 0.2,
                    active_coils: 5.0,
                    count: 2,
                    shear_modulus: None,
                    density: None,
                    free_length: None,
                },
                CoilGeometry {
                    wire_diameter: 0.025,
                    mean_diameter: 0.12,
                    active_coils: 7.0,
                    count: 2,
                    shear_modulus: None,
                    density: None,
                    free_length: None,
                },
            ],
            shear_modulus: STEEL_SHEAR_MODULUS,
            density: STEEL_DENSITY,
            allowable_stress: None,
            stress_limit: None,
        };
        let s = p.resolve().unwrap();
        let k0 = s.kinds[0].stiffness;
        let k1 = s.kinds[1].stiffness;
        assert!((s.stiffness - 2.0 * (k0 + k1)).abs() < 1e-9 * s.stiffness);
        assert!((2.0 * s.share(0) + 2.0 * s.share(1) - 1.0).abs() < 1e-15);
        assert!(s.check_stiffness(s.stiffness * 1.005).is_ok());
        let e = s.check_stiffness(s.stiffness * 1.015).unwrap_err();
        assert_eq!(e.key, "primary.stiffness");
        assert_eq!(
            e.problem,
            VehicleProblem::CoilStiffness {
                given: s.stiffness * 1.015,
                coils: s.stiffness,
                tolerance: STIFFNESS_TOLERANCE,
            }
        );
        assert!(
            e.to_string()
                .contains(&crate::limits::Sig(s.stiffness).to_string()),
            "{e}"
        );
    }

    #[test]
    fn bad_geometry_names_the_key() {
        let e = derive("", 0.04, 0.03, 5.0, 1, 80e9, 8000.0).unwrap_err();
        assert_eq!(e.key, "primary.coil.mean_diameter");
        assert_eq!(
            e.problem,
            VehicleProblem::SpringIndex {
                mean_diameter: 0.03,
                wire_diameter: 0.04,
            }
        );
        let e = derive("coils[1].", -1.0, 0.2, 5.0, 1, 80e9, 8000.0).unwrap_err();
        assert_eq!(e.key, "primary.coil.coils[1].wire_diameter");
        let e = derive("", 0.04, 0.2, 5.0, MAX_COUNT + 1, 80e9, 8000.0).unwrap_err();
        assert_eq!(
            e.problem,
            VehicleProblem::CountOutOfRange {
                value: MAX_COUNT + 1,
                min: 1,
                max: MAX_COUNT,
                unit: "coils per wheelset",
            }
        );
        assert_eq!(
            e.to_string(),
            "primary.coil.count: must lie in 1..=64 coils per wheelset, got 65"
        );
    }
}
