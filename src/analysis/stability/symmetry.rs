//! The split of the monodromy into the invariant subsystems of a symmetric model on its
//! symmetric orbits, and the symmetry adaptation of clusters of nearly degenerate modes.

use super::{ElementRates, FloquetProblem, OrbitLaws};
use crate::linalg::LuError;
use crate::model::SymmetryBlock;
use faer::Mat;

/// Size below which a mode's component in a symmetry block counts as zero, relative to the
/// largest mode's element coordinates.
const BLOCK_TOLERANCE: f64 = 1e-5;
/// Relative size of the cross-subsystem coupling along an orbit below which the orbit counts
/// as symmetric. Computed symmetric branches are symmetric only to the accuracy of the modal
/// basis, whose nearly degenerate symmetric/antisymmetric pairs the eigensolver separates to
/// about 1e-4: the paper vehicle's symmetric branch departs from symmetry by up to 4e-6 of its
/// scale beside its branch points. Neglecting a coupling this small moves the multipliers by
/// less than 3e-9 there (test `symmetry_split_multipliers_equal_the_whole_monodromy`), far
/// below the integration error; a symmetry-breaking branch is asymmetric at O(1) except at its
/// own branch point.
const ORBIT_TOLERANCE: f64 = 1e-5;

/// The monodromy of a symmetric orbit of a symmetric model, split into invariant subsystems.
///
/// Let the symmetry blocks `S_b` (orthonormal, N_e × d_b, mutually orthogonal and spanning the
/// element space) be invariant under the linearised element laws on a symmetric orbit. A mode
/// whose element coordinates `Bφ e_j` lie in a union of blocks `A` couples through the
/// kick `Bφᵀ k̃ Bφ` only to modes whose coordinates lie in `A`, because `k̃` maps `span S_A`
/// to itself and the other blocks are orthogonal to it. Grouping the blocks that share a mode
/// (union–find) makes the monodromy block-diagonal over the groups, each group integrated on
/// its own modes; modes with `Bφ e_j = 0` keep their linear multipliers `exp(λ_j T)`. The
/// split is used only where it holds: at each step the coupling `Qᵀ k̃ Q` between different
/// groups (Q the block bases) must vanish to a relative [`ORBIT_TOLERANCE`]. A
/// symmetry-breaking orbit that keeps part of the symmetry couples some groups and not others;
/// it is split over the coarser partition that merges the coupled groups
/// ([`SymmetryReduction::split`]), and an orbit that couples every group gets the whole
/// monodromy.
#[derive(Debug, Clone)]
pub(super) struct SymmetryReduction {
    /// Each group that has modes.
    pub(super) parts: Vec<Part>,
    /// True when the parts work in block coordinates (no dampers).
    projected: bool,
    /// `(ω_j, c_j)` of the modes that no element touches.
    pub(super) uncoupled: Vec<(f64, f64)>,
    /// The block bases of every group side by side (N_e × N_e, orthogonal).
    basis: Mat<f64>,
    /// The group of each column of `basis`.
    column_group: Vec<usize>,
    /// Groups (with or without modes), `0..groups`.
    groups: usize,
    /// For a coarser split (see [`Self::coarser`]), the group of this reduction that holds
    /// each group of the finest one; the finest holds `0..groups`.
    partition: Vec<usize>,
    /// The reductions that merge some of the finest groups, one per partition of the groups
    /// into two or more sets (only in the finest reduction, and only up to
    /// [`MAX_COARSENED_GROUPS`] groups). An orbit that breaks part of the symmetry (a branch
    /// that leaves the fore–aft mirror but keeps each bogie's flip) couples some groups and
    /// leaves others apart; its monodromy is split over the finest partition that its
    /// element laws respect.
    coarser: Vec<SymmetryReduction>,
}

/// Most groups for which [`SymmetryReduction`] prepares every coarser split: their count is
/// the Bell number of the groups less one (14 for the vehicle's four).
const MAX_COARSENED_GROUPS: usize = 6;

/// One invariant subsystem.
#[derive(Debug, Clone)]
pub(super) struct Part {
    /// The Floquet problem on the group's modes; its `bphi` is in the group's block
    /// coordinates when the reduction is projected.
    pub(super) problem: FloquetProblem,
    /// The columns of the reduction's basis that belong to the group.
    columns: Vec<usize>,
    /// `Q_gᵀ G_res Q_g`, the residual flexibility in the group's block coordinates (column-
    /// major), when the reduction is projected and has a residual.
    residual: Option<Vec<f64>>,
}

impl SymmetryReduction {
    fn new(fp: &FloquetProblem, blocks: &[SymmetryBlock]) -> Option<Self> {
        let ne = fp.bphi.nrows();
        let nb = blocks.len();
        if nb < 2
            || blocks.iter().any(|b| b.basis.nrows() != ne)
            || blocks.iter().map(|b| b.basis.ncols()).sum::<usize>() != ne
        {
            return None;
        }
        let basis = Mat::from_fn(ne, ne, |r, c| {
            let (mut b, mut c) = (0, c);
            while c >= blocks[b].basis.ncols() {
                c -= blocks[b].basis.ncols();
                b += 1;
            }
            blocks[b].basis[(r, c)]
        });
        let block_of_column: Vec<usize> = blocks
            .iter()
            .enumerate()
            .flat_map(|(b, bl)| std::iter::repeat_n(b, bl.basis.ncols()))
            .collect();
        // The blocks must be orthonormal and mutually orthogonal.
        let qtq = basis.transpose() * &basis;
        for i in 0..ne {
            for j in 0..ne {
                let target = if i == j { 1.0 } else { 0.0 };
                if (qtq[(i, j)] - target).abs() > 1e-10 {
                    return None;
                }
            }
        }
        // Each mode's components in the blocks, after symmetry-adapting the clusters of
        // degenerate modes.
        let mut omega = fp.omega.clone();
        let mut damping = fp.damping.clone();
        let mut bphi = fp.bphi.clone();
        let mut coords = basis.transpose() * &bphi; // N_e × h
        adapt_clusters(
            &mut omega,
            &mut damping,
            &mut bphi,
            &mut coords,
            &block_of_column,
            nb,
        );
        let norms: Vec<f64> = (0..fp.modes())
            .map(|j| (0..ne).map(|r| coords[(r, j)].powi(2)).sum::<f64>().sqrt())
            .collect();
        let largest = norms.iter().fold(0.0f64, |a, &b| a.max(b));
        let mut parent: Vec<usize> = (0..nb).collect();
        let mut touched_of_mode: Vec<Option<usize>> = Vec::with_capacity(fp.modes());
        for (j, &total) in norms.iter().enumerate() {
            if total <= BLOCK_TOLERANCE * largest {
                touched_of_mode.push(None);
                continue;
            }
            let touched = blocks_touched(coords.col(j), &block_of_column, nb, largest);
            for w in touched.windows(2) {
                let (a, b) = (root(&mut parent, w[0]), root(&mut parent, w[1]));
                parent[a] = b;
            }
            touched_of_mode.push(touched.first().copied());
        }
        // The residual flexibility in block coordinates, `Qᵀ G_res Q`; it must not couple
        // blocks of different groups either.
        let residual_q = fp.residual.as_ref().map(|g| basis.transpose() * g * &basis);
        if let Some(w) = &residual_q {
            let gmax = (0..ne * ne).fold(0.0f64, |a, i| a.max(w[(i / ne, i % ne)].abs()));
            for r in 0..ne {
                for c in 0..ne {
                    let (a, b) = (block_of_column[r], block_of_column[c]);
                    if a != b && w[(r, c)].abs() > BLOCK_TOLERANCE * gmax {
                        let (a, b) = (root(&mut parent, a), root(&mut parent, b));
                        parent[a] = b;
                    }
                }
            }
        }
        let roots: Vec<usize> = (0..nb).map(|b| root(&mut parent, b)).collect();
        let mut groups: Vec<usize> = roots.clone();
        groups.sort_unstable();
        groups.dedup();
        if groups.len() < 2 {
            return None;
        }
        let group_index = |b: usize| groups.iter().position(|&g| g == roots[b]).expect("root");
        let mut parts = Vec::new();
        let mut uncoupled = Vec::new();
        let projected = !fp.elements.iter().any(|e| e.kind.depends_on_velocity());
        for g in 0..groups.len() {
            let modes: Vec<usize> = touched_of_mode
                .iter()
                .enumerate()
                .filter(|(_, t)| t.is_some_and(|b| group_index(b) == g))
                .map(|(j, _)| j)
                .collect();
            if modes.is_empty() {
                continue;
            }
            // Without dampers each part lives in its own block coordinates (d_g of them):
            // `Q_gᵀ Bφ` and `Q_gᵀ k̃ Q_g`. Dampers keep the element coordinates, where their
            // rates are diagonal.
            let columns: Vec<usize> = (0..ne)
                .filter(|&c| group_index(block_of_column[c]) == g)
                .collect();
            let sub = if projected {
                Mat::from_fn(columns.len(), modes.len(), |r, j| {
                    coords[(columns[r], modes[j])]
                })
            } else {
                Mat::from_fn(ne, modes.len(), |l, j| bphi[(l, modes[j])])
            };
            parts.push(Part {
                problem: FloquetProblem {
                    omega: modes.iter().map(|&j| omega[j]).collect(),
                    damping: modes.iter().map(|&j| damping[j]).collect(),
                    bphi_t: sub.transpose().to_owned(),
                    gram: &sub * sub.transpose(),
                    bphi: sub,
                    residual: fp.residual.clone(),
                    residual_missing: fp.residual_missing,
                    elements: fp.elements.clone(),
                    harmonics: fp.harmonics,
                    reduction: None,
                    damping_matrix: None,
                    coupled: None,
                    cut_weight: fp.cut_weight,
                    integrator: fp.integrator,
                    exponential: std::sync::OnceLock::new(),
                },
                residual: residual_q.as_ref().filter(|_| projected).map(|gq| {
                    let mut v = Vec::with_capacity(columns.len() * columns.len());
                    for &j in &columns {
                        v.extend(columns.iter().map(|&i| gq[(i, j)]));
                    }
                    v
                }),
                columns,
            });
        }
        for (j, t) in touched_of_mode.iter().enumerate() {
            if t.is_none() {
                uncoupled.push((omega[j], damping[j]));
            }
        }
        let groups = groups.len();
        Some(Self {
            parts,
            projected,
            uncoupled,
            column_group: block_of_column.iter().map(|&b| group_index(b)).collect(),
            basis,
            groups,
            partition: (0..groups).collect(),
            coarser: Vec::new(),
        })
    }

    /// The finest reduction of `fp` over `blocks`, with every coarser split of its groups
    /// ([`Self::coarser`]).
    fn with_coarser(fp: &FloquetProblem, blocks: &[SymmetryBlock]) -> Option<Self> {
        let mut finest = Self::new(fp, blocks)?;
        if finest.groups > MAX_COARSENED_GROUPS {
            return Some(finest);
        }
        let ne = finest.basis.nrows();
        for partition in set_partitions(finest.groups) {
            let sets = partition.iter().max().map_or(0, |m| m + 1);
            if sets < 2 || sets == finest.groups {
                continue;
            }
            // One block per set: the finest groups' basis columns side by side.
            let merged: Vec<SymmetryBlock> = (0..sets)
                .map(|set| {
                    let cols: Vec<usize> = (0..ne)
                        .filter(|&c| partition[finest.column_group[c]] == set)
                        .collect();
                    SymmetryBlock {
                        name: format!("set {set}"),
                        basis: Mat::from_fn(ne, cols.len(), |r, j| finest.basis[(r, cols[j])]),
                    }
                })
                .collect();
            if let Some(mut c) = Self::new(fp, &merged) {
                // The merged blocks' groups are the sets, numbered as the blocks are.
                if c.groups == sets {
                    c.partition = partition;
                    finest.coarser.push(c);
                }
            }
        }
        Some(finest)
    }

    /// `w = Qᵀ diag(d) Q` (column-major, ne × ne, symmetric: each pair computed once) for the
    /// element rates `d` of one step.
    fn block_rates(&self, q: &[f64], d: &[f64], w: &mut [f64]) {
        let ne = self.basis.nrows();
        for c in 0..ne {
            let qc = &q[c * ne..(c + 1) * ne];
            for r in 0..=c {
                let qr = &q[r * ne..(r + 1) * ne];
                let v = qr.iter().zip(d).zip(qc).map(|((a, b), c)| a * b * c).sum();
                w[c * ne + r] = v;
                w[r * ne + c] = v;
            }
        }
    }

    /// The finest partition of the groups that the orbit keeps apart: groups a and b share a
    /// set when at some step `W = Qᵀ diag(k) Q` (or `Qᵀ diag(c) Q` for dampers) couples them
    /// above [`ORBIT_TOLERANCE`] of its largest entry. Sets are numbered by their first group.
    fn orbit_partition(&self, rates: &ElementRates) -> Vec<usize> {
        let ne = self.basis.nrows();
        let q: Vec<f64> = (0..ne * ne).map(|i| self.basis[(i % ne, i / ne)]).collect();
        let mut parent: Vec<usize> = (0..self.groups).collect();
        let mut w = vec![0.0; ne * ne];
        let mut link = |d: &[f64], parent: &mut Vec<usize>| {
            self.block_rates(&q, d, &mut w);
            let scale = w.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for c in 0..ne {
                for r in 0..ne {
                    let (a, b) = (self.column_group[r], self.column_group[c]);
                    if a != b && w[c * ne + r].abs() > ORBIT_TOLERANCE * scale {
                        let (a, b) = (root(parent, a), root(parent, b));
                        parent[a.max(b)] = a.min(b);
                    }
                }
            }
        };
        if rates.has_damper {
            for c in rates.damping.chunks(ne) {
                link(c, &mut parent);
            }
        }
        for k in rates.stiffness.chunks(ne) {
            link(k, &mut parent);
        }
        canonical((0..self.groups).map(|g| root(&mut parent, g)).collect())
    }

    /// The reduction that the orbit allows, with the laws of each of its parts along the
    /// orbit, or `None` when the orbit couples every group (it keeps none of the symmetry):
    /// the finest reduction when `W = Qᵀ diag(k) Q` (and `Qᵀ diag(c) Q` for dampers) vanishes
    /// between its groups at every step to a relative [`ORBIT_TOLERANCE`], otherwise the
    /// coarser one over [`Self::orbit_partition`]. In a projected part,
    /// `k̃_g = K_g (I + G_g K_g)⁻¹` with `K_g`, `G_g` the group's blocks of `W` and of the
    /// residual flexibility (both block-diagonal, so this is the group's block of the whole
    /// `k̃`); otherwise every part takes the whole `k̃` of `whole`.
    ///
    /// # Errors
    /// [`LuError`] when `I + G_g K_g` (or the whole `I + G_res k`) is singular at a step.
    pub(super) fn split(
        &self,
        rates: &ElementRates,
        whole: &FloquetProblem,
    ) -> Result<Option<(&SymmetryReduction, Vec<OrbitLaws>)>, LuError> {
        let partition = self.orbit_partition(rates);
        let reduction = if partition == self.partition {
            self
        } else {
            match self.coarser.iter().find(|c| c.partition == partition) {
                Some(c) => c,
                None => return Ok(None),
            }
        };
        Ok(Some((reduction, reduction.part_laws(rates, whole)?)))
    }

    /// The laws of each part along an orbit whose element laws keep the groups apart.
    ///
    /// # Errors
    /// As [`Self::split`].
    fn part_laws(
        &self,
        rates: &ElementRates,
        whole: &FloquetProblem,
    ) -> Result<Vec<OrbitLaws>, LuError> {
        let ne = self.basis.nrows();
        let steps = rates.stiffness.len() / ne;
        let q: Vec<f64> = (0..ne * ne).map(|i| self.basis[(i % ne, i / ne)]).collect();
        let mut w = vec![0.0; ne * ne];
        let mut out: Vec<OrbitLaws> = Vec::with_capacity(self.parts.len());
        if !self.projected {
            let laws = whole.kick_laws(rates)?;
            out.extend(self.parts.iter().map(|_| laws.clone()));
            return Ok(out);
        }
        for part in &self.parts {
            let d = part.columns.len();
            out.push(OrbitLaws {
                dim: d,
                stiffness: Vec::with_capacity(steps * d * d),
                damping: Vec::new(),
                has_damper: false,
            });
        }
        let mut a = vec![0.0; ne * ne];
        let mut inv = vec![0.0; ne * ne];
        for k in rates.stiffness.chunks(ne) {
            self.block_rates(&q, k, &mut w);
            for (part, o) in self.parts.iter().zip(out.iter_mut()) {
                let c = &part.columns;
                let d = c.len();
                let kg = |i: usize, j: usize| w[c[j] * ne + c[i]];
                let start = o.stiffness.len();
                match &part.residual {
                    Some(g) => {
                        // A = I + G_g K_g; k̃_g = K_g A⁻¹.
                        for j in 0..d {
                            for i in 0..d {
                                a[j * d + i] = f64::from(i == j)
                                    + (0..d).map(|m| g[m * d + i] * kg(m, j)).sum::<f64>();
                            }
                        }
                        crate::linalg::invert_in_place(&mut a[..d * d], d, &mut inv[..d * d])?;
                        for j in 0..d {
                            for i in 0..d {
                                o.stiffness
                                    .push((0..d).map(|m| kg(i, m) * inv[j * d + m]).sum());
                            }
                        }
                    }
                    None => {
                        for j in 0..d {
                            for i in 0..d {
                                o.stiffness.push(kg(i, j));
                            }
                        }
                    }
                }
                debug_assert_eq!(o.stiffness.len(), start + d * d);
            }
        }
        Ok(out)
    }
}

/// The root of `i` in a union–find forest, halving the path.
fn root(p: &mut [usize], mut i: usize) -> usize {
    while p[i] != i {
        p[i] = p[p[i]];
        i = p[i];
    }
    i
}

/// A partition given by a label per element, relabelled so that the sets are numbered in
/// the order of their first element (the restricted-growth form, one per partition).
fn canonical(labels: Vec<usize>) -> Vec<usize> {
    let mut seen: Vec<usize> = Vec::new();
    labels
        .iter()
        .map(|l| match seen.iter().position(|s| s == l) {
            Some(i) => i,
            None => {
                seen.push(*l);
                seen.len() - 1
            }
        })
        .collect()
}

/// Every partition of `0..n` in restricted-growth form: `p[0] = 0`, `p[i] ≤ 1 + max p[..i]`.
fn set_partitions(n: usize) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new()];
    for _ in 0..n {
        out = out
            .into_iter()
            .flat_map(|p: Vec<usize>| {
                let next = p.iter().max().map_or(0, |m| m + 1);
                (0..=next).map(move |v| {
                    let mut q = p.clone();
                    q.push(v);
                    q
                })
            })
            .collect();
    }
    out
}

impl FloquetProblem {
    /// symmetry blocks (the convention of [`crate::analysis::branching`]). Where the modes or the
    /// residual flexibility do not respect the blocks, the groups merge; when a single group
    /// remains, nothing changes.
    pub fn with_symmetry(mut self, blocks: &[SymmetryBlock]) -> Self {
        // Coupled modal damping need not respect the blocks; such a model is not split.
        if self.damping_matrix.is_none() {
            self.reduction = SymmetryReduction::with_coarser(&self, blocks);
        }
        self
    }

    /// The state sizes (2 × modes) of the invariant subsystems, with the count of uncoupled
    /// modes, when the problem is split by symmetry.
    pub fn subsystems(&self) -> Option<(Vec<usize>, usize)> {
        self.reduction.as_ref().map(|r| {
            (
                r.parts.iter().map(|p| 2 * p.problem.modes()).collect(),
                r.uncoupled.len(),
            )
        })
    }
}

/// Relative frequency gap below which neighbouring modes are candidates for one cluster.
pub(super) const CLUSTER_GAP: f64 = 1e-3;
/// Largest modal coupling `|(Rᵀ Λ R)_ij| / max λ` (and the same for the damping) that a
/// cluster rotation may leave off the diagonal.
const ROTATION_TOLERANCE: f64 = 1e-9;

/// Symmetry-adapts each cluster of nearly degenerate modes.
///
/// Modes whose frequencies nearly agree (a front and a rear spring's surge modes, the two
/// bogies' pitch) come out of the eigensolver mixed within their cluster: exactly degenerate
/// ones arbitrarily, nearly degenerate ones by the solver's error, which grows as the gap
/// shrinks. An orthogonal rotation `R` of the cluster, the eigenvectors of `Σ_b w_b C_bᵀ C_b`
/// (`C_b` the cluster's coordinates in block b, distinct weights `w_b`), makes every mode's
/// element coordinates lie in one block. It is kept only if it does, and if the modal
/// stiffness and damping stay diagonal: the rotated modes take `ω_i² = (RᵀΛR)_ii` and
/// `c_i = (Rᵀ diag(c) R)_ii`, and the off-diagonal terms dropped (the rotation angle times the
/// gap) must stay below [`ROTATION_TOLERANCE`].
fn adapt_clusters(
    omega: &mut [f64],
    damping: &mut [f64],
    bphi: &mut Mat<f64>,
    coords: &mut Mat<f64>,
    block_of_row: &[usize],
    blocks: usize,
) {
    let h = omega.len();
    let ne = coords.nrows();
    let scale = (0..h)
        .map(|j| coords.col(j).norm_l2())
        .fold(0.0f64, f64::max);
    let mut start = 0;
    while start < h {
        let mut end = start + 1;
        while end < h && (omega[end] - omega[end - 1]).abs() <= CLUSTER_GAP * omega[end] {
            end += 1;
        }
        let m = end - start;
        if m > 1 {
            let weight = |b: usize| 1.0 + 0.754_877_666_246_692_7 * b as f64;
            let a = Mat::from_fn(m, m, |i, j| {
                (0..ne)
                    .map(|r| {
                        weight(block_of_row[r]) * coords[(r, start + i)] * coords[(r, start + j)]
                    })
                    .sum::<f64>()
            });
            if let Ok(evd) = a.self_adjoint_eigen(faer::Side::Lower) {
                let rot = evd.U().to_owned();
                let c = coords.subcols(start, m) * &rot;
                let congruence = |d: &dyn Fn(usize) -> f64| {
                    Mat::from_fn(m, m, |i, j| {
                        (0..m)
                            .map(|k| rot[(k, i)] * rot[(k, j)] * d(start + k))
                            .sum::<f64>()
                    })
                };
                let stiffness = congruence(&|k| omega[k] * omega[k]);
                let rates = congruence(&|k| damping[k]);
                let diagonal = |x: &Mat<f64>| {
                    let top = (0..m).fold(0.0f64, |t, i| t.max(x[(i, i)].abs()));
                    (0..m).all(|i| {
                        (0..m).all(|j| i == j || x[(i, j)].abs() <= ROTATION_TOLERANCE * top)
                    })
                };
                let clean = (0..m)
                    .all(|j| blocks_touched(c.col(j), block_of_row, blocks, scale).len() <= 1);
                if clean && diagonal(&stiffness) && diagonal(&rates) {
                    let b = bphi.subcols(start, m) * &rot;
                    for i in 0..m {
                        omega[start + i] = stiffness[(i, i)].sqrt();
                        damping[start + i] = rates[(i, i)];
                        for r in 0..ne {
                            coords[(r, start + i)] = c[(r, i)];
                            bphi[(r, start + i)] = b[(r, i)];
                        }
                    }
                }
            }
        }
        start = end;
    }
}

/// The blocks in which the element coordinates `c` (in the block basis) have a part above
/// [`BLOCK_TOLERANCE`] times `scale` (the largest mode's), in increasing order.
fn blocks_touched(
    c: faer::ColRef<'_, f64>,
    block_of_row: &[usize],
    blocks: usize,
    scale: f64,
) -> Vec<usize> {
    let mut in_block = vec![0.0f64; blocks];
    for (r, v) in c.iter().enumerate() {
        in_block[block_of_row[r]] += v * v;
    }
    (0..blocks)
        .filter(|&b| in_block[b].sqrt() > BLOCK_TOLERANCE * scale)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The partitions of n elements number the Bell numbers 1, 1, 2, 5, 15, 52 (OEIS A000110),
    /// each once and in restricted-growth form.
    #[test]
    fn set_partitions_are_the_bell_numbers_of_distinct_partitions() {
        for (n, bell) in [(0, 1), (1, 1), (2, 2), (3, 5), (4, 15), (5, 52)] {
            let all = set_partitions(n);
            assert_eq!(all.len(), bell, "n = {n}");
            for p in &all {
                assert_eq!(&canonical(p.clone()), p, "{p:?} is not in canonical form");
            }
            let mut sorted = all.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), bell, "n = {n}: a partition repeats");
        }
    }

    /// Relabelling numbers the sets by their first element, whatever the labels were.
    #[test]
    fn canonical_numbers_sets_by_first_element() {
        assert_eq!(canonical(vec![3, 3, 1, 3]), vec![0, 0, 1, 0]);
        assert_eq!(canonical(vec![2, 0, 2, 0]), vec![0, 1, 0, 1]);
        assert_eq!(canonical(vec![5, 6, 7, 8]), vec![0, 1, 2, 3]);
    }
}
