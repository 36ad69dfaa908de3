//! The sparse path (Matrix Market input, shift-invert Lanczos, residual flexibility by sparse
//! static solves) against the dense path, its oracle, on the beam-frame car body of
//! `railvib fe` (the FE-scale targets: eigenvalues 1e-10 relative, receptances 1e-10, curves
//! 1e-9, on models up to 2000 DOFs); and the errors of bad `.mtx` input.

use railvib::analysis::stability::{FloquetFailure, FloquetProblem, StabilitySettings};
use railvib::condense::receptance::{CondensedBlocks, OutputBlocks, Receptance, ReceptanceMethod};
use railvib::config;
use railvib::continuation::Silent;
use railvib::jobs::frc::{self, BranchSearch, FrcOptions};
use railvib::modes::modal::{EigenSolver, ModalBasis, ModeSelection};
use railvib::structure::fe::{write_example, FrameBody};
use railvib::structure::system::{LinearSystem, SparseVector};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("railvib-sparse-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn job(dir: &Path, overrides: &[&str]) -> config::FrcJob {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    config::load_system_job(&dir.join("fe.toml"), &o).unwrap()
}

/// Both bases of one structure, the dense one as the oracle.
fn both(system: &LinearSystem, sel: ModeSelection) -> (ModalBasis, ModalBasis) {
    let d = ModalBasis::new_dense(system, sel).unwrap();
    let s = ModalBasis::new_sparse(system, sel).unwrap();
    assert_eq!(d.solver, EigenSolver::Dense);
    assert_eq!(s.solver, EigenSolver::Sparse);
    assert!(!s.complete && d.complete);
    (d, s)
}

/// Eigenvalues agree to 1e-10 relative, the rigid-body modes are found (three for the body on
/// four vertical springs: x, y and yaw; six for the free body), the modes are M-orthonormal
/// and each residual ‖Kφ − ω²Mφ‖/‖Kφ‖ is at round-off (the dense reduction refines its low
/// modes by subspace iteration, so both sides are accurate far below the 1e-10 asked).
#[test]
fn eigenvalues_match_dense() {
    for (free, rigid, dofs, h) in [
        (false, 3, 1000, 50),
        (true, 6, 1000, 30),
        (false, 3, 2000, 40),
    ] {
        let body = FrameBody {
            free,
            ..FrameBody::with_dofs(dofs)
        };
        let dir = tmp(&format!("eig-{free}-{dofs}"));
        write_example(&dir, &body, h, 0.02, 1e4).unwrap();
        let j = job(&dir, &[]);
        assert!(j.model.system.sparse().is_some());
        let (d, s) = both(&j.model.system, ModeSelection::Count(h));
        assert_eq!(d.rigid, rigid, "dense rigid modes");
        assert_eq!(s.rigid, rigid, "sparse rigid modes");
        assert_eq!(s.retained, h);
        for k in rigid..h {
            let (a, b) = (d.omega[k].powi(2), s.omega[k].powi(2));
            assert!(
                (a - b).abs() <= 1e-10 * a,
                "{dofs} DOFs free={free} mode {k}: ω² dense {a:e} sparse {b:e}"
            );
        }
        assert!(s.orthonormality <= 1e-12, "{}", s.orthonormality);
        for (k, r) in s.residuals.iter().enumerate() {
            assert!(*r <= 1e-8, "mode {k}: residual {r:e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

fn max_abs(b: &CondensedBlocks) -> f64 {
    b.bb.iter()
        .chain(&b.bp)
        .flatten()
        .fold(0.0f64, |m, z| m.max(z.norm()))
}

/// The condensed receptance with the residual flexibility of the truncated modes, sparse
/// against dense: the sparse path solves K + sM (the inertia-relief iteration for rigid-body
/// modes) by a sparse Cholesky factor with iterative refinement; the dense one solves
/// K + MΦ₀Φ₀ᵀM (the rigid-body modes given the eigenvalue 1) by a dense Cholesky factor, and
/// its modes come from the dense eigensolver, not Lanczos. Agreement to 1e-10 of the largest
/// block entry, at Ω below, between and above the retained modes (one Ω between modes 11 and
/// 12, at 1000 DOFs the near-degenerate 73.51 and 73.64 rad/s, where the resonant terms amplify
/// any error in the modes), for all harmonics, with and without rigid-body modes, at 1000 and
/// 2000 DOFs. The dense path
/// used to sum the truncated eigenvectors instead, whose mid-spectrum vectors carry errors of
/// ε‖K‖ over their gaps: that sum was 2.3e-9 of the largest entry away at 2ω₂₀.
#[test]
fn receptances_match_dense() {
    for (free, dofs) in [(false, 1000), (true, 1000), (false, 2000)] {
        let body = FrameBody {
            free,
            ..FrameBody::with_dofs(dofs)
        };
        let dir = tmp(&format!("rec-{free}-{dofs}"));
        write_example(&dir, &body, 20, 0.02, 1e4).unwrap();
        let j = job(&dir, &[]);
        let sys = &j.model.system;
        let (d, s) = both(sys, ModeSelection::Count(20));
        let mut att = j.model.attachments();
        if free {
            // The supports act against the ground, which a free body cannot carry statically:
            // each element is made self-equilibrated, b ← b − MΦ₀Φ₀ᵀb over the dense basis'
            // rigid-body modes (the same subspace as the sparse basis' to its accuracy).
            assert_eq!(d.rigid, 6);
            let n = sys.dofs();
            let mphi0 = sys.mass() * d.shapes.subcols(0, d.rigid);
            for b in &mut att.elements {
                let c: Vec<f64> = (0..d.rigid).map(|r| b.dot_col(&d.shapes, r)).collect();
                let mut v = vec![0.0; n];
                for &(i, w) in b.entries() {
                    v[i] += w;
                }
                for (i, vi) in v.iter_mut().enumerate() {
                    *vi -= (0..d.rigid).map(|r| mphi0[(i, r)] * c[r]).sum::<f64>();
                }
                *b = SparseVector::new(n, v.into_iter().enumerate());
            }
        }
        let h = 3;
        let rd = Receptance::new(sys, &d, &att, h, ReceptanceMethod::Modal, true).unwrap();
        let rs = Receptance::new(sys, &s, &att, h, ReceptanceMethod::Modal, true).unwrap();
        let ne = att.elements.len();
        let no = att.outputs.len();
        for omega in [
            3.0,
            17.0,
            0.5 * (d.omega[10] + d.omega[11]),
            2.0 * d.omega[19],
        ] {
            let (mut a, mut b) = (CondensedBlocks::new(h, ne), CondensedBlocks::new(h, ne));
            rd.condensed(omega, &mut a).unwrap();
            rs.condensed(omega, &mut b).unwrap();
            let scale = max_abs(&a);
            let worst =
                a.bb.iter()
                    .flatten()
                    .zip(b.bb.iter().flatten())
                    .chain(a.bp.iter().flatten().zip(b.bp.iter().flatten()))
                    .map(|(x, y)| (x - y).norm() / scale)
                    .fold(0.0, f64::max);
            eprintln!(
                "{dofs} DOFs, free={free}, Ω={omega:.3}: condensed blocks within {worst:.1e}"
            );
            for (x, y) in a.bb.iter().flatten().zip(b.bb.iter().flatten()) {
                assert!(
                    (x - y).norm() <= 1e-10 * scale,
                    "free={free} Ω={omega}: {x} vs {y}"
                );
            }
            for (x, y) in a.bp.iter().flatten().zip(b.bp.iter().flatten()) {
                assert!(
                    (x - y).norm() <= 1e-10 * scale,
                    "free={free} Ω={omega}: {x} vs {y}"
                );
            }
            let (mut oa, mut ob) = (OutputBlocks::new(h, ne, no), OutputBlocks::new(h, ne, no));
            rd.output_blocks(omega, &mut oa).unwrap();
            rs.output_blocks(omega, &mut ob).unwrap();
            let va: Vec<_> = oa.ob.iter().chain(&oa.op).flatten().collect();
            let vb: Vec<_> = ob.ob.iter().chain(&ob.op).flatten().collect();
            let so = va.iter().fold(0.0f64, |m, z| m.max(z.norm()));
            for (x, y) in va.iter().zip(&vb) {
                assert!(
                    (*x - *y).norm() <= 1e-10 * so,
                    "free={free} Ω={omega}: {x} vs {y}"
                );
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// The whole frequency-response curve of the car body on its four cubic supports, sparse
/// (the `auto` choice above 1000 DOFs) against `modal.eigensolver = "dense"`: the same points
/// (the continuation takes the same steps), every harmonic coefficient of every output within
/// 1e-9 of the largest.
#[test]
fn curves_match_dense() {
    let body = FrameBody::with_dofs(1100);
    let dir = tmp("curve");
    write_example(&dir, &body, 30, 0.02, 1e4).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::Single,
        stability: None,
    };
    let js = job(&dir, &[]);
    let jd = job(&dir, &["modal.eigensolver=\"dense\""]);
    assert_same_curves(&jd, &js, &opts);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Floquet stability on the sparse basis against the dense one, on the same car body. The
/// sparse basis holds only the 30 retained modes, so the residual flexibility of the truncated
/// ones, which the stability model needs to linearise the system the harmonic balance solved,
/// is the receptance's own `Bᵀ G_res B` from sparse static solves
/// (`FloquetProblem::for_condensed`). Every point has the same label and its largest
/// multiplier modulus within 1e-8 (measured 1.0e-10; with the residual flexibility left out,
/// the sparse path's multipliers differed from the dense ones by up to 0.54 and three labels
/// changed). Without the receptance, a Floquet problem asked for the residual correction on
/// the sparse basis refuses rather than analyse another system.
#[test]
fn stability_on_a_sparse_basis_matches_dense() {
    let body = FrameBody::with_dofs(1100);
    let dir = tmp("stability");
    write_example(&dir, &body, 30, 0.02, 1e4).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::Single,
        stability: Some(StabilitySettings::default()),
    };
    let js = job(&dir, &[]);
    let jd = job(&dir, &["modal.eigensolver=\"dense\""]);
    let rs = frc::run(&js, &opts, &mut Silent).unwrap();
    let rd = frc::run(&jd, &opts, &mut Silent).unwrap();
    assert!(rs.failure().is_none() && rd.failure().is_none());
    let floquets = |r: &frc::FrcResult| {
        r.rows()
            .map(|(_, p)| {
                let f = p.floquet.as_ref().and_then(|s| s.computed()).cloned();
                (p.omega, f.expect("multipliers at every point"))
            })
            .collect::<Vec<_>>()
    };
    let (s, d) = (floquets(&rs), floquets(&rd));
    assert!(
        d.len() > 20 && s.len() == d.len(),
        "{} vs {}",
        s.len(),
        d.len()
    );
    let stable = d.iter().filter(|(_, f)| f.is_stable()).count();
    assert!(
        stable > 0 && stable < d.len(),
        "{stable} of {} stable",
        d.len()
    );
    for ((w, fs), (_, fd)) in s.iter().zip(&d) {
        assert_eq!(fs.is_stable(), fd.is_stable(), "Ω = {w}: {fs:?} vs {fd:?}");
        assert!(
            (fs.max_abs - fd.max_abs).abs() <= 1e-8,
            "Ω = {w}: |μ| {} (sparse) vs {} (dense)",
            fs.max_abs,
            fd.max_abs
        );
    }
    let sparse = ModalBasis::new_sparse(&js.model.system, js.hb.modes).unwrap();
    assert!(!sparse.complete);
    let unknowns = vec![0.0; js.model.elements.len() * (2 * js.hb.harmonics + 1)];
    let refused = FloquetProblem::new(
        &sparse,
        &js.model.attachments(),
        &js.model.elements,
        js.hb.harmonics,
        true,
    )
    .floquet(&unknowns, s[0].0, &StabilitySettings::default());
    assert!(
        matches!(refused, Err(FloquetFailure::ResidualMissing)),
        "{refused:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The curves of the dense job `jd` and the sparse job `js`: both complete, more than 20 points,
/// the same number, every Ω within 1e-9 relative and every output coefficient within 1e-9 of
/// the largest.
fn assert_same_curves(
    jd: &railvib::config::FrcJob,
    js: &railvib::config::FrcJob,
    opts: &FrcOptions,
) {
    let rs = frc::run(js, opts, &mut Silent).unwrap();
    let rd = frc::run(jd, opts, &mut Silent).unwrap();
    assert!(rs.failure().is_none() && rd.failure().is_none());
    let pts = |r: &frc::FrcResult| r.rows().map(|(_, p)| p.clone()).collect::<Vec<_>>();
    let (a, b) = (pts(&rd), pts(&rs));
    assert!(a.len() > 20, "{} points", a.len());
    assert_eq!(a.len(), b.len());
    let scale = a
        .iter()
        .flat_map(|p| p.outputs.iter().flat_map(|o| o.coefficients.iter()))
        .fold(0.0f64, |m, &x| m.max(x.abs()));
    for (i, (p, q)) in a.iter().zip(&b).enumerate() {
        assert!(
            (p.omega - q.omega).abs() <= 1e-9 * p.omega,
            "point {i} of {}: Ω {} vs {}",
            a.len(),
            p.omega,
            q.omega
        );
        for (x, y) in p.outputs.iter().zip(&q.outputs) {
            for (u, v) in x.coefficients.iter().zip(&y.coefficients) {
                assert!((u - v).abs() <= 1e-9 * scale, "Ω={}: {u} vs {v}", p.omega);
            }
        }
    }
}

const BIN: &str = env!("CARGO_BIN_EXE_railvib");

/// Each bad input is refused with an error that names the configuration key and the matrix
/// file, and `railvib modes` writes nothing.
#[test]
fn bad_mtx_input_is_refused() {
    let dir = tmp("bad");
    let good_m = "%%MatrixMarket matrix coordinate real symmetric\n3 3 3\n1 1 1\n2 2 1\n3 3 1\n";
    let good_k =
        "%%MatrixMarket matrix coordinate real symmetric\n3 3 5\n1 1 2\n2 1 -1\n2 2 2\n3 2 -1\n3 3 2\n";
    let cases: [(&str, &str, &str, &[&str]); 6] = [
        (
            "%%MatrixMarket matrix array real general\n3 3\n1\n0\n0\n0\n1\n0\n0\n0\n1\n",
            good_k,
            "system.mass",
            &["only `coordinate`"],
        ),
        (
            good_m,
            "%%MatrixMarket matrix coordinate real symmetric\n3 3 2\n1 1 2\n4 1 -1\n",
            "system.stiffness",
            &["row index 4 is out of range 1..=3", "K.mtx"],
        ),
        (
            good_m,
            "%%MatrixMarket matrix coordinate real symmetric\n3 3 4\n1 1 2\n2 1 -1\n1 2 -2\n3 3 2\n",
            "system.stiffness",
            &["declared symmetric", "K.mtx"],
        ),
        (
            good_m,
            "%%MatrixMarket matrix coordinate real general\n3 3 4\n1 1 2\n2 1 -1\n2 2 2\n3 3 2\n",
            "system.stiffness",
            &["not symmetric", "K.mtx"],
        ),
        (
            "%%MatrixMarket matrix coordinate real symmetric\n2 2 2\n1 1 1\n2 2 1\n",
            good_k,
            "system.mass",
            &["M.mtx", "2×2", "3×3"],
        ),
        (
            "%%MatrixMarket matrix coordinate real symmetric\n3 3 3\n1 1 1\n2 2 -1\n3 3 1\n",
            good_k,
            "system.mass",
            &["not positive definite", "M.mtx"],
        ),
    ];
    for (i, (m, k, key, wants)) in cases.iter().enumerate() {
        std::fs::write(dir.join("M.mtx"), m).unwrap();
        std::fs::write(dir.join("K.mtx"), k).unwrap();
        let cfg = dir.join("c.toml");
        std::fs::write(
            &cfg,
            "[system]\nmass = \"M.mtx\"\nstiffness = \"K.mtx\"\nmodal_damping = 0.01\n\
             [[force]]\ndof = 0\namplitude = 1.0\n[[output]]\nname = \"x\"\ndof = 0\n\
             [continuation]\nomega_start = 0.5\nomega_end = 1.5\n",
        )
        .unwrap();
        let out = dir.join(format!("out{i}"));
        let r = std::process::Command::new(BIN)
            .args([
                "modes",
                cfg.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_ne!(r.status.code(), Some(0), "case {i} accepted");
        assert!(err.contains(key), "case {i}: {err} does not name {key}");
        for w in *wants {
            assert!(err.contains(w), "case {i}: {err} does not contain {w}");
        }
        assert!(!out.exists(), "case {i} wrote {}", out.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `verify` rebuilds every DOF and needs every mode: on a structure whose sparse eigensolver
/// computed only the lowest ones it is refused with the reason and the way out, exit 1, not a
/// panic (examples/fe: 1056 DOFs, above the automatic choice's 1000).
#[test]
fn verify_refuses_a_partial_sparse_basis() {
    let out = std::env::temp_dir().join(format!("railvib-sparse-verify-{}", std::process::id()));
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_railvib"))
        .args([
            "verify",
            "examples/fe/fe.toml",
            "--at",
            "5",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("eigensolver = \"dense\""), "{stderr}");
    assert!(!out.exists(), "nothing is written");
}

/// The body of `railvib fe` with a viscous damping matrix that the modes do not diagonalise:
/// `C = a·M + c_s Σ e_s e_sᵀ`, mass-proportional damping (a = 2·0.01·ω_b) plus a vertical
/// dashpot of `c_s = 2·0.05·ω_b·m/4` at each of the four supports (ω_b the bounce frequency on
/// the supports, m the body's mass), written as `damping.mtx` and named in `fe.toml` instead of
/// the modal ratios.
fn nonproportional(dir: &Path, body: &FrameBody, modes: usize) {
    use railvib::structure::mtx::write_mtx_symmetric;
    let model = write_example(dir, body, modes, 0.02, 1e4).unwrap();
    let mass = railvib::structure::fe::total_mass(&model);
    let wb = (4.0 * body.support_stiffness / mass).sqrt();
    let cs = 2.0 * 0.05 * wb * mass / 4.0;
    let mut t = Vec::new();
    let m = &model.mass;
    for j in 0..m.ncols() {
        for (&i, &v) in m.row_idx_of_col_raw(j).iter().zip(m.val_of_col(j)) {
            t.push(faer::sparse::Triplet::new(i, j, 2.0 * 0.01 * wb * v));
        }
    }
    for &s in &model.supports {
        t.push(faer::sparse::Triplet::new(s, s, cs));
    }
    let c = faer::sparse::SparseColMat::try_new_from_triplets(m.nrows(), m.ncols(), &t).unwrap();
    write_mtx_symmetric(&dir.join("damping.mtx"), &c, "test damping (N s/m)").unwrap();
    let toml = std::fs::read_to_string(dir.join("fe.toml")).unwrap();
    let toml = toml.replace("modal_damping = 0.02", "damping = \"damping.mtx\"");
    std::fs::write(dir.join("fe.toml"), toml).unwrap();
}

/// Largest entry of every block, element × element and element × load and their
/// Ω-derivatives.
fn max_all(b: &CondensedBlocks) -> f64 {
    b.bb.iter()
        .chain(&b.bp)
        .chain(&b.d_bb)
        .chain(&b.d_bp)
        .flatten()
        .fold(0.0f64, |m, z| m.max(z.norm()))
}

/// The direct receptance with non-proportional damping: the sparse path (one sparse complex
/// LU of K − (kΩ)²M + ikΩC per harmonic, symbolic factorisation shared) against the dense
/// path (a dense complex LU of the same matrix, `receptance.rs`), two independent
/// factorisations of one matrix. Every block (element × element, element × load, their
/// Ω-derivatives, output × element, output × load) at every harmonic, at Ω below, between and
/// above the modes near the bounce, within 1e-10 of the largest entry (the FE-scale receptance
/// target). The body on its supports has three rigid-body modes (x, y, yaw), deflated in
/// harmonic 0's static solve; the free body cannot carry the supports' cubic springs (a
/// harmonic-0 element force on a free body has no steady state).
#[test]
fn direct_receptance_matches_dense() {
    for dofs in [1000, 2000] {
        let free = false;
        let body = FrameBody::with_dofs(dofs);
        let dir = tmp(&format!("direct-{free}"));
        nonproportional(&dir, &body, 20);
        let j = job(&dir, &[]);
        let sys = &j.model.system;
        assert!(sys.sparse().is_some_and(|p| p.damping.is_some()));
        let (d, s) = both(sys, ModeSelection::Count(20));
        assert!(!d.is_proportional() && !s.is_proportional());
        let att = j.model.attachments();
        let h = 3;
        let rd = Receptance::new(sys, &d, &att, h, ReceptanceMethod::Auto, true).unwrap();
        let rs = Receptance::new(sys, &s, &att, h, ReceptanceMethod::Auto, true).unwrap();
        assert!(!rd.is_modal() && !rs.is_modal());
        let (ne, no) = (att.elements.len(), att.outputs.len());
        for omega in [
            3.0,
            17.0,
            0.5 * (d.omega[10] + d.omega[11]),
            2.0 * d.omega[19],
        ] {
            let (mut a, mut b) = (CondensedBlocks::new(h, ne), CondensedBlocks::new(h, ne));
            rd.condensed(omega, &mut a).unwrap();
            rs.condensed(omega, &mut b).unwrap();
            let scale = max_all(&a);
            let pairs = [
                (&a.bb, &b.bb),
                (&a.bp, &b.bp),
                (&a.d_bb, &b.d_bb),
                (&a.d_bp, &b.d_bp),
            ];
            for (which, (x, y)) in pairs.iter().enumerate() {
                for (u, v) in x.iter().flatten().zip(y.iter().flatten()) {
                    assert!(
                        (u - v).norm() <= 1e-10 * scale,
                        "free={free} Ω={omega} block {which}: {u} vs {v}"
                    );
                }
            }
            let (mut oa, mut ob) = (OutputBlocks::new(h, ne, no), OutputBlocks::new(h, ne, no));
            rd.output_blocks(omega, &mut oa).unwrap();
            rs.output_blocks(omega, &mut ob).unwrap();
            let va: Vec<_> = oa.ob.iter().chain(&oa.op).flatten().collect();
            let vb: Vec<_> = ob.ob.iter().chain(&ob.op).flatten().collect();
            let so = va.iter().fold(0.0f64, |m, z| m.max(z.norm()));
            assert!(so > 0.0);
            for (x, y) in va.iter().zip(&vb) {
                assert!(
                    (*x - *y).norm() <= 1e-10 * so,
                    "free={free} Ω={omega}: {x} vs {y}"
                );
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// The whole curve with non-proportional damping (so the direct receptance at every point),
/// `modal.eigensolver = "sparse"` (sparse LU) against `"dense"` (dense LU), on a 288-DOF body
/// (3 rings: the dense LU per point keeps the test short): the same points, every harmonic
/// coefficient within 1e-9 of the largest (the FE-scale curve target). The steps are fixed
/// (`min_step = max_step = step`, no angle or resonance limit that could bind): with the
/// adaptive control the two paths, which agree to about 1e-11 at each point, take different
/// steps where a Newton iteration count sits on the edge of its tolerance (3 against 2
/// iterations), and the curves are then sampled at different Ω.
#[test]
fn direct_curves_match_dense() {
    let body = FrameBody::with_dofs(288);
    let dir = tmp("direct-curve");
    nonproportional(&dir, &body, 12);
    let opts = FrcOptions {
        search: BranchSearch::Single,
        stability: None,
    };
    let fixed = [
        "continuation.step=0.01",
        "continuation.min_step=0.01",
        "continuation.max_step=0.01",
        "continuation.max_angle=1.5",
        "continuation.resonance_resolution=1.0",
    ];
    let with = |solver: &str| {
        let mut o: Vec<&str> = fixed.to_vec();
        o.push(solver);
        job(&dir, &o)
    };
    let js = with("modal.eigensolver=\"sparse\"");
    let jd = with("modal.eigensolver=\"dense\"");
    assert_same_curves(&jd, &js, &opts);
    std::fs::remove_dir_all(&dir).unwrap();
}
