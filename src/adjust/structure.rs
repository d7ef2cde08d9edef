//! The layout of a solve: which blocks are reduced (kept in the factored system),
//! eliminated (Schur) or fixed; where every observation block's whitened residuals and
//! Jacobians live; and the block-sparse upper-triangular pattern of the reduced normal
//! matrix S in compressed-column form, with precomputed positions of every block pair
//! that an observation block or an eliminated block contributes to.

use super::error::AdjustError;
use super::problem::Problem;
use rayon::prelude::*;

/// Role of a parameter block in a solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Fixed,
    /// Kept in the reduced system: index into `Layout::reduced`.
    Reduced(usize),
    /// Eliminated by the Schur complement: index into `Layout::eliminated`.
    Eliminated(usize),
}

/// A free block of an observation block, as the solver sees it (24 bytes: there are
/// millions of them).
#[derive(Clone, Copy, Debug)]
pub struct FreeParam {
    pub role: Role,
    position: u16,
    tangent: u16,
    jac_offset: u32,
}

impl FreeParam {
    /// Position among the observation block's parameters.
    #[inline]
    pub fn position(&self) -> usize {
        self.position as usize
    }
    /// Tangent size of the block.
    #[inline]
    pub fn tangent(&self) -> usize {
        self.tangent as usize
    }
    /// Offset of this block's m × tangent Jacobian inside the observation's Jacobian
    /// storage.
    #[inline]
    pub fn jac_offset(&self) -> usize {
        self.jac_offset as usize
    }
}

/// `v` as a u32 index of the layout, or the problem that makes it too large.
fn index_u32(v: usize, what: &str) -> Result<u32, AdjustError> {
    u32::try_from(v)
        .ok()
        .filter(|&x| x != u32::MAX)
        .ok_or_else(|| {
            AdjustError::Problem(format!("{what} ({v}) exceeds the layout's 32-bit indices"))
        })
}

/// The largest tangent size of a block the Schur complement eliminates.
pub const MAX_ELIMINATED_SIZE: usize = 9;

/// One active observation block (48 bytes; its free blocks in `Layout::free`).
#[derive(Clone, Debug)]
pub struct ResLayout {
    pub index: usize,
    pub m: usize,
    pub e_offset: usize,
    pub j_offset: usize,
    /// Its free blocks: `Layout::free[free.0..free.1]`.
    free: (u32, u32),
    /// The eliminated block it touches (at most one; `u32::MAX`: none).
    eliminated: u32,
    /// Where the entries of the pairs (a ≤ b) of its reduced blocks start in
    /// `Layout::pair_pos`.
    pair_start: u32,
}

impl ResLayout {
    /// The eliminated block it touches, if any.
    #[inline]
    pub fn eliminated(&self) -> Option<usize> {
        (self.eliminated != u32::MAX).then_some(self.eliminated as usize)
    }
    /// Index of its first pair entry in `Layout::pair_pos`.
    #[inline]
    pub fn pair_start(&self) -> usize {
        self.pair_start as usize
    }
    /// Its free blocks, in the flat array of all of them (`Layout::free`).
    #[inline]
    pub fn free_in<'a>(&self, free: &'a [FreeParam]) -> &'a [FreeParam] {
        &free[self.free.0 as usize..self.free.1 as usize]
    }
}

/// The length of an observation block's Jacobian storage: m × the tangent sizes of its
/// free blocks.
fn jac_len(m: usize, free: &[FreeParam]) -> usize {
    free.iter().map(|f| m * f.tangent()).sum()
}

/// The reduced blocks among a list of free blocks, in parameter order.
fn reduced_of(free: &[FreeParam]) -> impl Iterator<Item = usize> + '_ {
    free.iter().filter_map(|f| match f.role {
        Role::Reduced(c) => Some(c),
        _ => None,
    })
}

/// A reduced or eliminated block.
#[derive(Clone, Copy, Debug)]
pub struct BlockInfo {
    pub param: usize,
    pub offset: usize,
    pub size: usize,
}

/// The tangent dimension a list of consecutive blocks spans.
fn end_of(list: &[BlockInfo]) -> usize {
    list.last().map_or(0, |b| b.offset + b.size)
}

/// Everything precomputed for a solve.
#[derive(Clone, Debug)]
pub struct Layout {
    pub roles: Vec<Role>,
    pub reduced: Vec<BlockInfo>,
    pub eliminated: Vec<BlockInfo>,
    /// Dimension of the reduced system.
    pub n: usize,
    /// Total dimension of eliminated blocks.
    pub n_eliminated: usize,
    pub residuals: Vec<ResLayout>,
    /// The free blocks of every observation block, one after the other.
    pub free: Vec<FreeParam>,
    pub n_residuals: usize,
    pub j_len: usize,
    /// CSC upper-triangular pattern of S.
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// Offset of block row a inside the scalar columns of block column b (a ≤ b).
    pub pair_offset: PairOffsets,
    /// Flattened pair entries: the offset of block row a in the columns of block b, for
    /// each pair (a ≤ b) an observation block or an eliminated block couples (the
    /// entries of S it updates, in the order it visits its pairs).
    pub pair_pos: Vec<u32>,
    /// Per eliminated block: observation indices (into `residuals`) touching it.
    pub elim_res_ptr: Vec<usize>,
    pub elim_res: Vec<usize>,
    /// Per eliminated block: the distinct reduced blocks coupled to it (sorted).
    pub elim_cam_ptr: Vec<usize>,
    pub elim_cam: Vec<usize>,
    /// Per eliminated block: pair entries (a ≤ b over its cameras), into `pair_pos`.
    pub elim_pairs: Vec<(usize, usize)>,
    /// Observation indices touching no eliminated block.
    pub direct: Vec<usize>,
}

impl Layout {
    /// Index into S's values of column `c_local` of reduced block `b`, at the start of the
    /// rows of the block whose offset in that column is `offset_in_col`.
    #[inline]
    pub fn col_start(&self, b: usize, c_local: usize, offset_in_col: u32) -> usize {
        self.col_ptr[self.reduced[b].offset + c_local] + offset_in_col as usize
    }

    /// The free blocks of an observation block.
    #[inline]
    pub fn free_of(&self, rl: &ResLayout) -> &[FreeParam] {
        rl.free_in(&self.free)
    }

    /// The length of an observation block's Jacobian storage (m × its free tangent sizes).
    pub fn jac_len_of(&self, rl: &ResLayout) -> usize {
        jac_len(rl.m, self.free_of(rl))
    }

    /// Builds the layout. `schur` chooses elimination of eliminable blocks.
    pub fn build(problem: &Problem, schur: bool) -> Result<Layout, AdjustError> {
        let (mut roles, reduced, mut eliminated) = assign_roles(problem, schur)?;
        order_eliminated(problem, &mut roles, &mut eliminated);
        let (n, ne) = (end_of(&reduced), end_of(&eliminated));
        let (mut residuals, free, n_residuals, j_len) = residual_layout(problem, &roles)?;
        let inc = Incidence::new(&residuals, &free, eliminated.len());
        let (col_ptr, row_idx, pair_offset) = pattern(&reduced, n, &residuals, &free, &inc);
        // Pair positions per observation and per eliminated block.
        let mut pair_pos = Vec::new();
        let list =
            |k: usize, out: &mut Vec<usize>| out.extend(reduced_of(residuals[k].free_in(&free)));
        let res_pairs = push_pairs(residuals.len(), list, &pair_offset, &mut pair_pos);
        for (r, range) in residuals.iter_mut().zip(res_pairs) {
            r.pair_start = index_u32(range.0, "pair entries")?;
        }
        let cams_of = |e: usize, out: &mut Vec<usize>| out.extend_from_slice(inc.cams(e));
        let elim_pairs = push_pairs(eliminated.len(), cams_of, &pair_offset, &mut pair_pos);
        index_u32(pair_pos.len(), "pair entries")?;
        Ok(Layout {
            roles,
            reduced,
            eliminated,
            n,
            n_eliminated: ne,
            n_residuals,
            j_len,
            residuals,
            free,
            col_ptr,
            row_idx,
            pair_offset,
            pair_pos,
            elim_res_ptr: inc.res_ptr,
            elim_res: inc.res,
            elim_cam_ptr: inc.cam_ptr,
            elim_cam: inc.cam,
            elim_pairs,
            direct: inc.direct,
        })
    }

    /// The reduced blocks coupled in S to more others than [`dense_degree`] allows
    /// (calibration, a GPS shift per block): the factor's ordering puts them last.
    ///
    /// [`dense_degree`]: super::ordering::dense_degree
    pub fn dense_reduced(&self) -> Vec<usize> {
        let mut degree = vec![0usize; self.reduced.len()];
        for &(a, b) in self.pair_offset.keys() {
            if a != b {
                degree[a as usize] += 1;
                degree[b as usize] += 1;
            }
        }
        let limit = super::ordering::dense_degree(self.reduced.len());
        (0..degree.len()).filter(|&b| degree[b] > limit).collect()
    }

    /// The observations touching eliminated block `e`.
    pub fn elim_residuals(&self, e: usize) -> &[usize] {
        &self.elim_res[self.elim_res_ptr[e]..self.elim_res_ptr[e + 1]]
    }

    /// The reduced blocks coupled to eliminated block `e`.
    pub fn elim_cams(&self, e: usize) -> &[usize] {
        &self.elim_cam[self.elim_cam_ptr[e]..self.elim_cam_ptr[e + 1]]
    }
}

/// Roles of all blocks, and the reduced and eliminated blocks in layout order.
type Roles = (Vec<Role>, Vec<BlockInfo>, Vec<BlockInfo>);

/// The role of every block: fixed (or unobserved: an error), reduced, or eliminated.
fn assign_roles(problem: &Problem, schur: bool) -> Result<Roles, AdjustError> {
    let nb = problem.blocks.len();
    let mut roles = vec![Role::Fixed; nb];
    let mut reduced = Vec::new();
    let mut eliminated = Vec::new();
    // Which blocks are touched by an active observation.
    let mut touched = vec![false; nb];
    for r in problem.residuals.iter().filter(|r| r.active) {
        for p in &r.params {
            touched[p.0] = true;
        }
    }
    let mut unobserved = Vec::new();
    for (i, b) in problem.blocks.iter().enumerate() {
        if b.fixed {
            continue;
        }
        if !touched[i] {
            unobserved.push(b.name.clone());
            continue;
        }
        let t = b.tangent_size();
        if t == 0 {
            continue;
        }
        // The elimination kernels hold V_p on the stack: larger blocks stay reduced.
        let eliminate = schur && b.eliminable && t <= MAX_ELIMINATED_SIZE;
        let (list, role): (&mut Vec<BlockInfo>, fn(usize) -> Role) = if eliminate {
            (&mut eliminated, Role::Eliminated)
        } else {
            (&mut reduced, Role::Reduced)
        };
        roles[i] = role(list.len());
        list.push(BlockInfo {
            param: i,
            offset: end_of(list),
            size: t,
        });
    }
    if !unobserved.is_empty() {
        return Err(AdjustError::RankDefect {
            blocks: unobserved,
            detail: "free parameter block(s) that no active observation involves".into(),
        });
    }
    Ok((roles, reduced, eliminated))
}

/// The layout of every active observation block in the residual and Jacobian buffers,
/// their free blocks one after the other; the total residual count and Jacobian length.
/// Each block's free parameters are found in parallel (millions of observation blocks),
/// the offsets by a running sum after.
fn residual_layout(
    problem: &Problem,
    roles: &[Role],
) -> Result<(Vec<ResLayout>, Vec<FreeParam>, usize, usize), AdjustError> {
    let mut active: Vec<usize> = (0..problem.residuals.len())
        .filter(|&i| problem.residuals[i].active)
        .collect();
    group_by_eliminated(problem, roles, &mut active);
    // Counts first, so that each block's free list is written in place into the flat
    // array (millions of small allocations would stay resident as fragments).
    let counts: Vec<usize> = active
        .par_iter()
        .map(|&i| {
            let r = &problem.residuals[i];
            r.params
                .iter()
                .filter(|p| roles[p.0] != Role::Fixed)
                .count()
        })
        .collect();
    let mut bounds = Vec::with_capacity(counts.len() + 1);
    bounds.push(0);
    for c in &counts {
        bounds.push(bounds[bounds.len() - 1] + c);
    }
    let total = bounds[counts.len()];
    index_u32(total, "free blocks of the observation blocks")?;
    let unset = FreeParam {
        role: Role::Fixed,
        position: 0,
        tangent: 0,
        jac_offset: 0,
    };
    let mut free = vec![unset; total];
    let pieces = split_at_boundaries(&mut free, &bounds);
    let mut residuals: Vec<ResLayout> = active
        .par_iter()
        .zip(pieces)
        .map(|(&idx, out)| one_residual_layout(problem, roles, idx, out))
        .collect::<Result<_, _>>()?;
    let (mut e_off, mut j_off) = (0, 0);
    for (k, r) in residuals.iter_mut().enumerate() {
        r.e_offset = e_off;
        r.j_offset = j_off;
        r.free = (bounds[k] as u32, bounds[k + 1] as u32);
        e_off += r.m;
        j_off += jac_len(r.m, r.free_in(&free));
    }
    Ok((residuals, free, e_off, j_off))
}

/// Renumbers the eliminated blocks by the first reduced block (in layout order) that an
/// active observation couples them with (stable: ties, and blocks coupled to none, keep the
/// problem's order). Consecutive points then update neighbouring blocks of S and read
/// neighbouring parameters, whatever order the points came in (an SfM export numbers
/// them in the order it triangulated them). Points already in that order keep it.
fn order_eliminated(problem: &Problem, roles: &mut [Role], eliminated: &mut [BlockInfo]) {
    let mut first = vec![usize::MAX; eliminated.len()];
    for r in problem.residuals.iter().filter(|r| r.active) {
        let mut e = None;
        let mut c = usize::MAX;
        for p in &r.params {
            match roles[p.0] {
                Role::Eliminated(i) => e = Some(i),
                Role::Reduced(i) => c = c.min(i),
                Role::Fixed => {}
            }
        }
        if let Some(e) = e {
            first[e] = first[e].min(c);
        }
    }
    if first.windows(2).all(|w| w[0] <= w[1]) {
        return;
    }
    let mut order: Vec<usize> = (0..eliminated.len()).collect();
    order.sort_by_key(|&e| first[e]);
    let old: Vec<BlockInfo> = eliminated.to_vec();
    let mut offset = 0;
    for (new, &e) in order.iter().enumerate() {
        let b = old[e];
        roles[b.param] = Role::Eliminated(new);
        eliminated[new] = BlockInfo {
            param: b.param,
            offset,
            size: b.size,
        };
        offset += b.size;
    }
}

/// Orders the observation blocks so that those of each eliminated block are consecutive,
/// eliminated block by eliminated block (stable: in the problem's order within each; an
/// observation block without one stays after the block before it). The Schur elimination
/// then reads each point's Jacobians from one stretch of memory, whatever order the
/// observations came in (an SfM export lists them image by image: 2–3× slower assembly
/// at 10,000 images). Observations already grouped keep their order.
fn group_by_eliminated(problem: &Problem, roles: &[Role], active: &mut [usize]) {
    let mut last = 0usize;
    let mut keyed: Vec<(usize, usize)> = active
        .iter()
        .map(|&i| {
            let own = problem.residuals[i]
                .params
                .iter()
                .find_map(|p| match roles[p.0] {
                    Role::Eliminated(e) => Some(e),
                    _ => None,
                });
            last = own.unwrap_or(last);
            (last, i)
        })
        .collect();
    if keyed.windows(2).all(|w| w[0].0 <= w[1].0) {
        return;
    }
    keyed.par_sort_by_key(|&(key, _)| key);
    for (a, (_, i)) in active.iter_mut().zip(keyed) {
        *a = i;
    }
}

/// The free parameters of observation block `idx`, into `free` (as many as it has;
/// offsets filled by the caller).
fn one_residual_layout(
    problem: &Problem,
    roles: &[Role],
    idx: usize,
    free: &mut [FreeParam],
) -> Result<ResLayout, AdjustError> {
    let r = &problem.residuals[idx];
    let m = r.model.residual_count();
    let mut slots = free.iter_mut();
    let mut jo = 0;
    let mut elim = u32::MAX;
    for (pos, p) in r.params.iter().enumerate() {
        let role = roles[p.0];
        if role == Role::Fixed {
            continue;
        }
        let t = problem.blocks[p.0].tangent_size();
        if let Role::Eliminated(e) = role {
            if elim != u32::MAX {
                return Err(AdjustError::Problem(format!(
                    "observation block (group '{}', tag {}) involves two eliminable blocks; the Schur path allows one",
                    problem.groups[r.group.0], r.tag
                )));
            }
            elim = index_u32(e, "eliminated blocks")?;
        }
        let too_many = || {
            AdjustError::Problem(format!(
                "observation block (group '{}', tag {}) is too large for the layout ({} parameter blocks, {m} observations)",
                problem.groups[r.group.0],
                r.tag,
                r.params.len()
            ))
        };
        let slot = slots
            .next()
            .ok_or_else(|| AdjustError::Numerical("internal: free blocks miscounted".into()))?;
        *slot = FreeParam {
            role,
            position: u16::try_from(pos).map_err(|_| too_many())?,
            tangent: u16::try_from(t).map_err(|_| too_many())?,
            jac_offset: u32::try_from(jo).map_err(|_| too_many())?,
        };
        jo += m * t;
    }
    Ok(ResLayout {
        index: idx,
        m,
        e_offset: 0,
        j_offset: 0,
        free: (0, 0),
        eliminated: elim,
        pair_start: 0,
    })
}

/// Which observations and which reduced blocks touch each eliminated block.
struct Incidence {
    res_ptr: Vec<usize>,
    res: Vec<usize>,
    cam_ptr: Vec<usize>,
    cam: Vec<usize>,
    direct: Vec<usize>,
}

impl Incidence {
    fn new(residuals: &[ResLayout], free: &[FreeParam], nel: usize) -> Incidence {
        let mut count = vec![0usize; nel + 1];
        for r in residuals {
            if let Some(e) = r.eliminated() {
                count[e + 1] += 1;
            }
        }
        for i in 0..nel {
            count[i + 1] += count[i];
        }
        let res_ptr = count.clone();
        let mut fill = count;
        let mut res = vec![0; residuals.len()];
        let mut direct = Vec::new();
        for (k, r) in residuals.iter().enumerate() {
            match r.eliminated() {
                Some(e) => {
                    res[fill[e]] = k;
                    fill[e] += 1;
                }
                None => direct.push(k),
            }
        }
        res.truncate(res_ptr[nel]);
        let mut cam_ptr = vec![0usize; nel + 1];
        let mut cam = Vec::new();
        for e in 0..nel {
            let mut cams: Vec<usize> = res[res_ptr[e]..res_ptr[e + 1]]
                .iter()
                .flat_map(|&k| reduced_of(residuals[k].free_in(free)))
                .collect();
            cams.sort_unstable();
            cams.dedup();
            cam.extend_from_slice(&cams);
            cam_ptr[e + 1] = cam.len();
        }
        Incidence {
            res_ptr,
            res,
            cam_ptr,
            cam,
            direct,
        }
    }

    fn cams(&self, e: usize) -> &[usize] {
        &self.cam[self.cam_ptr[e]..self.cam_ptr[e + 1]]
    }
}

pub type PairOffsets = super::pairs::PairMap<(u32, u32), u32>;

/// The upper CSC pattern of S and the offset of each block pair (a ≤ b) in its columns.
fn pattern(
    reduced: &[BlockInfo],
    n: usize,
    residuals: &[ResLayout],
    free: &[FreeParam],
    inc: &Incidence,
) -> (Vec<usize>, Vec<usize>, PairOffsets) {
    let nr = reduced.len();
    let mut cols: Vec<Vec<u32>> = vec![Vec::new(); nr];
    let add_pairs = |list: &[usize], cols: &mut Vec<Vec<u32>>| {
        for (i, &a) in list.iter().enumerate() {
            for &b in &list[i..] {
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                cols[b].push(a as u32);
            }
        }
    };
    let mut list = Vec::new();
    for r in residuals {
        list.clear();
        list.extend(reduced_of(r.free_in(free)));
        add_pairs(&list, &mut cols);
    }
    for e in 0..inc.cam_ptr.len().saturating_sub(1) {
        add_pairs(inc.cams(e), &mut cols);
    }
    let mut col_ptr = vec![0usize; n + 1];
    let mut row_idx = Vec::new();
    let mut pair_offset = PairOffsets::default();
    for (b, rows) in cols.iter_mut().enumerate() {
        rows.sort_unstable();
        rows.dedup();
        let mut off = 0;
        for &a in rows.iter() {
            // An offset within one column of S: below n, which the layout's u32 indices
            // already bound.
            pair_offset.insert((a, b as u32), off as u32);
            off += reduced[a as usize].size;
        }
        let bi = reduced[b];
        for q in 0..bi.size {
            let c = bi.offset + q;
            for &a in rows.iter() {
                let ai = reduced[a as usize];
                if a as usize == b {
                    row_idx.extend(ai.offset..=c);
                } else {
                    row_idx.extend(ai.offset..ai.offset + ai.size);
                }
            }
            col_ptr[c + 1] = row_idx.len();
        }
    }
    (col_ptr, row_idx, pair_offset)
}

/// Splits `buf` into consecutive mutable pieces at the given increasing boundaries
/// (offsets from its start: piece i is `bounds[i]..bounds[i + 1]`), for parallel work on
/// disjoint parts.
pub(crate) fn split_at_boundaries<'a, T>(
    mut buf: &'a mut [T],
    bounds: &[usize],
) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (a, b) = std::mem::take(&mut buf).split_at_mut(w[1] - w[0]);
        out.push(a);
        buf = b;
    }
    out
}

/// Appends the pair entries (a ≤ b) of `count` block lists (`list(i, out)` appends the
/// i-th to `out`), in list order; each list's range in `pair_pos`. In parallel: sizes
/// first, then chunks of lists fill their own consecutive part.
fn push_pairs(
    count: usize,
    list: impl Fn(usize, &mut Vec<usize>) + Sync,
    pair_offset: &PairOffsets,
    pair_pos: &mut Vec<u32>,
) -> Vec<(usize, usize)> {
    let sizes: Vec<usize> = (0..count)
        .into_par_iter()
        .map_init(Vec::new, |buf, i| {
            buf.clear();
            list(i, buf);
            buf.len() * (buf.len() + 1) / 2
        })
        .collect();
    let start = pair_pos.len();
    let mut ranges = Vec::with_capacity(count);
    let mut at = start;
    for &n in &sizes {
        ranges.push((at, at + n));
        at += n;
    }
    pair_pos.resize(at, 0);
    // Chunks of lists, each with the slice of pair_pos its lists fill.
    let per_chunk = count.div_ceil(256).max(1);
    let firsts: Vec<usize> = (0..count).step_by(per_chunk).collect();
    let bounds: Vec<usize> = firsts
        .iter()
        .map(|&f| ranges[f].0 - start)
        .chain(std::iter::once(at - start))
        .collect();
    let parts = split_at_boundaries(&mut pair_pos[start..], &bounds);
    firsts.into_par_iter().zip(parts).for_each(|(first, out)| {
        let mut buf = Vec::new();
        let mut w = 0;
        for i in first..(first + per_chunk).min(count) {
            buf.clear();
            list(i, &mut buf);
            for (j, &a) in buf.iter().enumerate() {
                for &b in &buf[j..] {
                    let (a, b) = if a <= b { (a, b) } else { (b, a) };
                    out[w] = pair_offset
                        .get(&(a as u32, b as u32))
                        .copied()
                        .unwrap_or(u32::MAX);
                    w += 1;
                }
            }
        }
    });
    ranges
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adjust::problem::{Model, Noise};
    use std::sync::Arc;

    /// e = x + p − 1 of a camera-like block x and a point-like block p (one component each).
    struct Sum;
    impl Model for Sum {
        fn residual_count(&self) -> usize {
            1
        }
        fn parameter_sizes(&self) -> &[usize] {
            &[1, 1]
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
            r[0] = p[0][0] + p[1][0] - 1.0;
            if let Some(j) = j {
                j.copy_from_slice(&[1.0, 1.0]);
            }
        }
    }

    /// Four cameras, six points; (camera, point) observations in the given order.
    fn problem(obs: &[(usize, usize)], points_reversed: bool) -> Problem {
        let mut prob = Problem::new();
        let cams: Vec<_> = (0..4)
            .map(|i| prob.add_block(format!("c{i}"), &[0.0]).unwrap())
            .collect();
        let mut pts = [None; 6];
        let order: Vec<usize> = if points_reversed {
            (0..6).rev().collect()
        } else {
            (0..6).collect()
        };
        for i in order {
            let p = prob.add_block(format!("p{i}"), &[0.0]).unwrap();
            prob.set_eliminable(p, true).unwrap();
            pts[i] = Some(p);
        }
        for (k, &(c, p)) in obs.iter().enumerate() {
            let pid = pts[p].unwrap();
            prob.add_residual(
                "obs",
                k as u64,
                Arc::new(Sum),
                &Noise::Sigmas(vec![1.0]),
                &[cams[c], pid],
            )
            .unwrap();
        }
        prob
    }

    /// Each eliminated block's observations consecutive, in the problem's order, and the
    /// eliminated blocks by their first camera.
    fn grouped(layout: &Layout) -> bool {
        let elim: Vec<usize> = layout
            .residuals
            .iter()
            .filter_map(|r| r.eliminated())
            .collect();
        let runs = elim.windows(2).all(|w| w[0] <= w[1]);
        let within = layout
            .residuals
            .windows(2)
            .all(|w| w[0].eliminated() != w[1].eliminated() || w[0].index < w[1].index);
        let first: Vec<usize> = (0..layout.eliminated.len())
            .map(|e| layout.elim_cams(e)[0])
            .collect();
        runs && within && first.windows(2).all(|w| w[0] <= w[1])
    }

    #[test]
    fn observations_are_grouped_by_point_and_points_by_their_first_camera() {
        // Image by image (as SfM exports list them), points created in reverse; point p
        // seen from cameras p/2 and p/2 + 1.
        let image_major: Vec<(usize, usize)> = (0..4)
            .flat_map(|c| {
                (0..6)
                    .filter(move |p| c >= p / 2 && c < p / 2 + 2)
                    .map(move |p| (c, p))
            })
            .collect();
        let prob = problem(&image_major, true);
        let layout = Layout::build(&prob, true).unwrap();
        assert!(grouped(&layout));
        assert_eq!(layout.residuals.len(), image_major.len());
        assert!(
            layout.residuals.windows(2).any(|w| w[0].index > w[1].index),
            "reordered"
        );
        // Offsets follow the new order.
        assert!(layout
            .residuals
            .windows(2)
            .all(|w| w[1].e_offset == w[0].e_offset + w[0].m && w[1].j_offset > w[0].j_offset));
        // Already grouped, points in order of their first camera: nothing moves.
        let mut point_major = image_major.clone();
        point_major.sort_by_key(|&(c, p)| (p, c));
        let prob = problem(&point_major, false);
        let layout = Layout::build(&prob, true).unwrap();
        assert!(grouped(&layout));
        let idx: Vec<usize> = layout.residuals.iter().map(|r| r.index).collect();
        assert!(
            idx.iter().enumerate().all(|(k, &i)| i == k),
            "{idx:?} {point_major:?}"
        );
        assert!(layout
            .eliminated
            .iter()
            .enumerate()
            .all(|(e, b)| b.param == 4 + e));
    }
}
