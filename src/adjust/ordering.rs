//! The fill-reducing ordering of the reduced normal matrix S, chosen on its *block* graph.
//!
//! Each parameter block (an exterior orientation, a GPS shift, the boresight, …) is one
//! vertex; two blocks are adjacent when S couples them. Eliminating the blocks in order
//! π gives the block columns of the Cholesky factor the structure
//!
//! ```text
//! struct(k) = { i > k : (π_i, π_k) adjacent }  ∪  ⋃_{c child of k} struct(c) \ {k},
//! ```
//!
//! a child c of k being a column whose first structure entry is k (the elimination tree).
//! With s_k the scalar size of block π_k and r_k = Σ_{i ∈ struct(k)} s_i the scalar rows
//! below its diagonal block, factorising costs about
//!
//! ```text
//! flops(π) = Σ_k  s_k r_k² + s_k² r_k + s_k³ / 3
//! ```
//!
//! (the update of the trailing matrix, the triangular solve of the rows, the dense
//! Cholesky of the diagonal block); the selected inverse costs about twice as much on the
//! same structure.
//!
//! Two orderings are computed and the cheaper by that count is kept:
//! - **AMD** (faer's approximate minimum degree): greedy, local; best on small or
//!   irregular graphs.
//! - **Nested dissection** (METIS' `NodeND`: multilevel vertex separators, each
//!   separator ordered after the two halves it separates): on the grid-like camera graph
//!   of a photogrammetric block it needs less work — on a 100 × 100 block 2.8e10 instead
//!   of 3.5e10 flops by the count below and 7 % fewer factor entries. Blocks coupled to a large share of the others
//!   (calibration, one GPS shift per block: degree above max(16, 10 √n), AMD's own rule for
//!   dense rows) are taken out of the graph first and ordered last, as they would only
//!   hide the grid's structure from the partitioner.
//!
//! Ties keep AMD. The ordering keeps each block's scalar columns together and in order, so
//! the factor's supernodes follow the blocks. The chosen order is then put in a postorder
//! of its elimination tree (children before parents, every subtree contiguous; the same
//! fill and flops): each subtree of the factor is then one range of columns and of
//! storage, which the tree-parallel factorisation ([`super::supernodal`]) hands to a
//! thread, and chains of the tree are adjacent, which makes the supernodes larger.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMat;

/// AMD's threshold for a dense row of a graph of n vertices: max(16, 10 √n). A block
/// with more neighbours than this is coupled to a large share of the others (calibration,
/// one GPS shift per block).
pub(crate) fn dense_degree(n: usize) -> usize {
    ((10.0 * (n as f64).sqrt()) as usize).max(16)
}

/// The block graph of an upper CSC pattern: block of each scalar, and for each block its
/// neighbours (both triangles, no self loop, sorted).
struct BlockGraph {
    sizes: Vec<usize>,
    adj_ptr: Vec<usize>,
    adj: Vec<usize>,
}

impl BlockGraph {
    /// None without a block structure (fewer than two blocks, or bounds that do not cover
    /// 0..n increasingly).
    fn new(n: usize, col_ptr: &[usize], row_idx: &[usize], bounds: &[usize]) -> Option<Self> {
        let nb = bounds.len().checked_sub(1)?;
        if nb < 2 || bounds[0] != 0 || bounds[nb] != n || bounds.windows(2).any(|w| w[0] >= w[1]) {
            return None;
        }
        let mut block_of = vec![0usize; n];
        for b in 0..nb {
            block_of[bounds[b]..bounds[b + 1]].fill(b);
        }
        // Upper block pattern (a < b in block column b), then both triangles.
        let mut upper: Vec<Vec<usize>> = vec![Vec::new(); nb];
        let mut seen = vec![usize::MAX; nb];
        for b in 0..nb {
            for j in bounds[b]..bounds[b + 1] {
                for &i in row_idx.get(col_ptr[j]..col_ptr[j + 1])? {
                    let a = *block_of.get(i)?;
                    if a < b && seen[a] != b {
                        seen[a] = b;
                        upper[b].push(a);
                    }
                }
            }
        }
        let mut degree = vec![0usize; nb];
        for (b, rows) in upper.iter().enumerate() {
            degree[b] += rows.len();
            for &a in rows {
                degree[a] += 1;
            }
        }
        let mut adj_ptr = Vec::with_capacity(nb + 1);
        adj_ptr.push(0);
        for d in &degree {
            adj_ptr.push(adj_ptr[adj_ptr.len() - 1] + d);
        }
        let mut fill = adj_ptr.clone();
        let mut adj = vec![0usize; adj_ptr[nb]];
        for (b, rows) in upper.iter().enumerate() {
            for &a in rows {
                adj[fill[b]] = a;
                fill[b] += 1;
                adj[fill[a]] = b;
                fill[a] += 1;
            }
        }
        for b in 0..nb {
            adj[adj_ptr[b]..adj_ptr[b + 1]].sort_unstable();
        }
        let sizes = bounds.windows(2).map(|w| w[1] - w[0]).collect();
        Some(BlockGraph {
            sizes,
            adj_ptr,
            adj,
        })
    }

    fn len(&self) -> usize {
        self.sizes.len()
    }

    fn neighbours(&self, b: usize) -> &[usize] {
        &self.adj[self.adj_ptr[b]..self.adj_ptr[b + 1]]
    }

    /// AMD's threshold for a dense row ([`dense_degree`]).
    fn dense_degree(&self) -> usize {
        dense_degree(self.len())
    }

    /// The elimination order (block indices) from faer's AMD.
    fn amd(&self) -> Option<Vec<usize>> {
        let nb = self.len();
        // faer takes the upper triangle (a ≤ b), diagonal included.
        let mut col_ptr = Vec::with_capacity(nb + 1);
        let mut rows = Vec::new();
        col_ptr.push(0);
        for b in 0..nb {
            rows.extend(self.neighbours(b).iter().copied().filter(|&a| a < b));
            rows.push(b);
            col_ptr.push(rows.len());
        }
        let sym = SymbolicSparseColMat::<usize>::new_checked(nb, nb, col_ptr, None, rows);
        let (mut perm, mut inv) = (vec![0usize; nb], vec![0usize; nb]);
        let nnz = sym.compute_nnz();
        let mut mem =
            MemBuffer::try_new(faer::sparse::linalg::amd::order_scratch::<usize>(nb, nnz)).ok()?;
        faer::sparse::linalg::amd::order(
            &mut perm,
            &mut inv,
            sym.as_ref(),
            Default::default(),
            MemStack::new(&mut mem),
        )
        .ok()?;
        Some(perm)
    }

    /// The elimination order from METIS' nested dissection of the graph without its dense
    /// vertices, which follow in index order.
    fn nested_dissection(&self) -> Option<Vec<usize>> {
        let nb = self.len();
        let dense = self.dense_degree();
        let is_dense: Vec<bool> = (0..nb).map(|b| self.neighbours(b).len() > dense).collect();
        let kept: Vec<usize> = (0..nb).filter(|&b| !is_dense[b]).collect();
        let mut local = vec![usize::MAX; nb];
        for (k, &b) in kept.iter().enumerate() {
            local[b] = k;
        }
        let idx = |v: usize| i32::try_from(v).ok();
        let mut xadj = Vec::with_capacity(kept.len() + 1);
        let mut adjncy = Vec::new();
        xadj.push(0);
        for &b in &kept {
            for &a in self.neighbours(b) {
                if !is_dense[a] {
                    adjncy.push(idx(local[a])?);
                }
            }
            xadj.push(idx(adjncy.len())?);
        }
        let vwgt: Vec<i32> = kept
            .iter()
            .map(|&b| idx(self.sizes[b]))
            .collect::<Option<_>>()?;
        let order = metis::node_nd(xadj, adjncy, vwgt)?;
        let mut out: Vec<usize> = order.into_iter().map(|k| kept[k]).collect();
        out.extend((0..nb).filter(|&b| is_dense[b]));
        Some(out)
    }

    /// The factorisation's flop count for an elimination order (module docs).
    #[cfg(test)]
    fn flops(&self, order: &[usize]) -> f64 {
        self.elimination(order).0
    }

    /// The flop count (module docs) and the elimination tree (parent of each position)
    /// of an elimination order, from the block structure of each column of the factor.
    fn elimination(&self, order: &[usize]) -> (f64, Vec<Option<usize>>) {
        let nb = self.len();
        let mut pos = vec![0usize; nb];
        for (k, &b) in order.iter().enumerate() {
            pos[b] = k;
        }
        // Structures of columns whose parent is not reached yet, and each column's children.
        let mut structs: Vec<Vec<usize>> = vec![Vec::new(); nb];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); nb];
        let mut total = 0.0;
        let mut parents = vec![None; nb];
        let mut merged = Vec::new();
        for k in 0..nb {
            merged.clear();
            merged.extend(
                self.neighbours(order[k])
                    .iter()
                    .map(|&a| pos[a])
                    .filter(|&i| i > k),
            );
            for c in std::mem::take(&mut children[k]) {
                merged.extend(
                    std::mem::take(&mut structs[c])
                        .into_iter()
                        .filter(|&i| i > k),
                );
            }
            merged.sort_unstable();
            merged.dedup();
            let s = self.sizes[order[k]] as f64;
            let r: f64 = merged.iter().map(|&i| self.sizes[order[i]] as f64).sum();
            total += s * r * r + s * s * r + s * s * s / 3.0;
            if let Some(&parent) = merged.first() {
                children[parent].push(k);
                structs[k] = merged.clone();
                parents[k] = Some(parent);
            }
        }
        (total, parents)
    }
}

/// The scalar permutation (forward: the original index at each position; inverse) for
/// the cheaper of AMD and nested dissection on the block graph of an upper CSC pattern;
/// None without a block structure (see [`BlockGraph::new`]).
pub(crate) fn block_ordering(
    n: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
    bounds: &[usize],
) -> Option<(Vec<usize>, Vec<usize>)> {
    let g = BlockGraph::new(n, col_ptr, row_idx, bounds)?;
    let scored = |order: Vec<usize>| {
        let (flops, parent) = g.elimination(&order);
        (flops, order, parent)
    };
    let amd = g.amd().map(scored);
    let nd = g.nested_dissection().map(scored);
    let (_, order, parent) = match (amd, nd) {
        (Some(a), Some(d)) => {
            if d.0 < a.0 {
                d
            } else {
                a
            }
        }
        (Some(a), None) => a,
        (None, Some(d)) => d,
        (None, None) => return None,
    };
    let order = postordered(&order, &parent);
    let mut fwd = Vec::with_capacity(n);
    for &b in &order {
        fwd.extend(bounds[b]..bounds[b + 1]);
    }
    let mut inv = vec![0usize; n];
    for (k, &i) in fwd.iter().enumerate() {
        inv[i] = k;
    }
    Some((fwd, inv))
}

/// The same elimination order in a postorder of its elimination tree (children before
/// their parent, each subtree contiguous, children in their order): the same fill and
/// flops, and each subtree of the factor a contiguous range that a thread can take.
fn postordered(order: &[usize], parent: &[Option<usize>]) -> Vec<usize> {
    let nb = order.len();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); nb];
    for (k, p) in parent.iter().enumerate() {
        if let Some(p) = *p {
            children[p].push(k);
        }
    }
    let mut out = Vec::with_capacity(nb);
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for root in (0..nb).filter(|&k| parent[k].is_none()) {
        stack.push((root, 0));
        while let Some((k, next)) = stack.pop() {
            if let Some(&c) = children[k].get(next) {
                stack.push((k, next + 1));
                stack.push((c, 0));
            } else {
                out.push(order[k]);
            }
        }
    }
    out
}

/// METIS behind a safe interface.
mod metis {
    use metis_sys::{idx_t, METIS_NodeND, METIS_SetDefaultOptions, METIS_NOPTIONS};
    use std::sync::Mutex;

    /// METIS' random generator (GKlib) is process-global state: one call at a time.
    static METIS: Mutex<()> = Mutex::new(());

    /// The elimination order (vertex at each position) of METIS' nested dissection of a
    /// graph in CSR form (both directions of every edge, no self loop); None if the graph
    /// is malformed or METIS reports an error.
    pub(super) fn node_nd(
        mut xadj: Vec<idx_t>,
        mut adjncy: Vec<idx_t>,
        mut vwgt: Vec<idx_t>,
    ) -> Option<Vec<usize>> {
        let n = xadj.len().checked_sub(1)?;
        // The checks METIS relies on: offsets increasing from 0 to the edge count,
        // neighbours in range and never the vertex itself, one weight per vertex.
        let well_formed = xadj[0] == 0
            && xadj.windows(2).all(|w| w[0] <= w[1])
            && usize::try_from(xadj[n]).ok() == Some(adjncy.len())
            && vwgt.len() == n
            && vwgt.iter().all(|&w| w > 0)
            && (0..n).all(|v| {
                adjncy[xadj[v] as usize..xadj[v + 1] as usize]
                    .iter()
                    .all(|&a| a >= 0 && (a as usize) < n && a as usize != v)
            });
        if !well_formed {
            return None;
        }
        if n == 0 {
            return Some(Vec::new());
        }
        let mut nvtxs = idx_t::try_from(n).ok()?;
        let mut options = [0 as idx_t; METIS_NOPTIONS as usize];
        let (mut perm, mut iperm) = (vec![0 as idx_t; n], vec![0 as idx_t; n]);
        let _one_at_a_time = METIS.lock().unwrap_or_else(|e| e.into_inner());
        // SAFETY: `options` has METIS_NOPTIONS entries; the graph was checked above to be
        // the CSR form METIS reads (n + 1 offsets, in-range neighbours, n weights); `perm`
        // and `iperm` hold n entries each, which is all METIS writes. METIS keeps no
        // pointer past the call.
        let rc = unsafe {
            METIS_SetDefaultOptions(options.as_mut_ptr());
            METIS_NodeND(
                &mut nvtxs,
                xadj.as_mut_ptr(),
                adjncy.as_mut_ptr(),
                vwgt.as_mut_ptr(),
                options.as_mut_ptr(),
                perm.as_mut_ptr(),
                iperm.as_mut_ptr(),
            )
        };
        if rc != metis_sys::rstatus_et_METIS_OK {
            return None;
        }
        // perm[k] is the vertex at position k; a permutation, or nothing.
        let mut seen = vec![false; n];
        let mut order = Vec::with_capacity(n);
        for &v in &perm {
            let v = usize::try_from(v).ok().filter(|&v| v < n && !seen[v])?;
            seen[v] = true;
            order.push(v);
        }
        Some(order)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The upper scalar pattern of an nx × ny grid of blocks of `s` scalars, each block
    /// coupled with its 8 neighbours, plus one block (the last) coupled to every other.
    fn grid_of_blocks(
        nx: usize,
        ny: usize,
        s: usize,
    ) -> (usize, Vec<usize>, Vec<usize>, Vec<usize>) {
        let nb = nx * ny + 1;
        let n = nb * s;
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); nb];
        for y in 0..ny {
            for x in 0..nx {
                let b = y * nx + x;
                for (dx, dy) in [(1i64, 0i64), (0, 1), (1, 1), (-1, 1)] {
                    let (x2, y2) = (x as i64 + dx, y as i64 + dy);
                    if x2 >= 0 && (x2 as usize) < nx && (y2 as usize) < ny {
                        let b2 = y2 as usize * nx + x2 as usize;
                        cols[b.max(b2)].push(b.min(b2));
                    }
                }
                cols[nb - 1].push(b);
            }
        }
        let (mut col_ptr, mut row_idx) = (vec![0], Vec::new());
        for (b, rows) in cols.iter_mut().enumerate() {
            rows.push(b);
            rows.sort_unstable();
            for q in 0..s {
                for &a in rows.iter() {
                    let top = if a == b { q + 1 } else { s };
                    row_idx.extend(a * s..a * s + top);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let bounds = (0..=nb).map(|b| b * s).collect();
        (n, col_ptr, row_idx, bounds)
    }

    fn is_block_permutation(fwd: &[usize], inv: &[usize], bounds: &[usize]) -> bool {
        let n = fwd.len();
        let mut seen = vec![false; n];
        let perm = fwd
            .iter()
            .all(|&i| i < n && !std::mem::replace(&mut seen[i], true));
        let inverse = (0..n).all(|k| inv[fwd[k]] == k);
        // Each block's columns consecutive and in order.
        let blocks = bounds.windows(2).all(|w| {
            let p = inv[w[0]];
            (w[0]..w[1]).all(|i| inv[i] == p + (i - w[0]))
        });
        perm && inverse && blocks
    }

    #[test]
    fn nested_dissection_beats_minimum_degree_on_a_large_grid_and_is_chosen() {
        let (n, col_ptr, row_idx, bounds) = grid_of_blocks(60, 60, 2);
        let g = BlockGraph::new(n, &col_ptr, &row_idx, &bounds).unwrap();
        assert_eq!(g.len(), 3601);
        // The calibration-like block is dense and ordered last by nested dissection.
        let nd = g.nested_dissection().unwrap();
        assert_eq!(nd.last(), Some(&3600));
        let amd = g.amd().unwrap();
        let (f_nd, f_amd) = (g.flops(&nd), g.flops(&amd));
        assert!(f_nd < 0.9 * f_amd, "nd {f_nd:e} amd {f_amd:e}");
        // The chosen scalar permutation is nested dissection's, block by block.
        let (fwd, inv) = block_ordering(n, &col_ptr, &row_idx, &bounds).unwrap();
        assert!(is_block_permutation(&fwd, &inv, &bounds));
        let chosen: Vec<usize> = fwd.iter().step_by(2).map(|&i| i / 2).collect();
        assert_eq!(chosen, postordered(&nd, &g.elimination(&nd).1));
        // In postorder, with the same work.
        let (f_chosen, parent) = g.elimination(&chosen);
        assert!(super::super::supernodal::postorder_firsts(&parent).is_some());
        assert!((f_chosen - f_nd).abs() <= 1e-12 * f_nd);
        // Deterministic: the same order again.
        assert_eq!(g.nested_dissection().unwrap(), nd);
    }

    #[test]
    fn the_flop_count_matches_a_dense_symbolic_elimination() {
        // A small irregular graph: count the fill by eliminating a dense boolean matrix.
        let (n, col_ptr, row_idx, bounds) = grid_of_blocks(5, 4, 3);
        let g = BlockGraph::new(n, &col_ptr, &row_idx, &bounds).unwrap();
        let nb = g.len();
        let order: Vec<usize> = (0..nb).rev().collect();
        let mut m = vec![vec![false; nb]; nb];
        for (b, row) in m.iter_mut().enumerate() {
            for &a in g.neighbours(b) {
                row[a] = true;
            }
        }
        let mut want = 0.0;
        for (k, &v) in order.iter().enumerate() {
            let later: Vec<usize> = order[k + 1..]
                .iter()
                .copied()
                .filter(|&u| m[v][u])
                .collect();
            for &a in &later {
                for &b in &later {
                    if a != b {
                        m[a][b] = true;
                    }
                }
            }
            let s = g.sizes[v] as f64;
            let r: f64 = later.iter().map(|&u| g.sizes[u] as f64).sum();
            want += s * r * r + s * s * r + s * s * s / 3.0;
        }
        assert!((g.flops(&order) - want).abs() <= 1e-9 * want);
    }

    #[test]
    fn malformed_graphs_are_refused_before_metis_sees_them() {
        // Self loop, neighbour out of range, offsets not ending at the edge count.
        assert!(metis::node_nd(vec![0, 1, 2], vec![0, 0], vec![1, 1]).is_none());
        assert!(metis::node_nd(vec![0, 1, 2], vec![1, 5], vec![1, 1]).is_none());
        assert!(metis::node_nd(vec![0, 1, 3], vec![1, 0], vec![1, 1]).is_none());
        assert!(metis::node_nd(vec![0, 1, 2], vec![1, 0], vec![1]).is_none());
        assert_eq!(
            metis::node_nd(vec![0, 1, 2], vec![1, 0], vec![1, 1]).map(|o| o.len()),
            Some(2)
        );
        // Too few blocks, or bounds not covering the pattern: no block ordering.
        let (n, col_ptr, row_idx, _) = grid_of_blocks(3, 3, 2);
        assert!(block_ordering(n, &col_ptr, &row_idx, &[0, n]).is_none());
        assert!(block_ordering(n, &col_ptr, &row_idx, &[0, 2, n - 1]).is_none());
    }

    #[test]
    fn a_factor_in_nested_dissection_order_solves_and_inverts_on_the_pattern() {
        use crate::adjust::factor::Factoriser;
        let (n, col_ptr, row_idx, bounds) = grid_of_blocks(24, 24, 2);
        let g = BlockGraph::new(n, &col_ptr, &row_idx, &bounds).unwrap();
        let (fwd, _) = block_ordering(n, &col_ptr, &row_idx, &bounds).unwrap();
        let chosen: Vec<usize> = fwd.iter().step_by(2).map(|&i| i / 2).collect();
        let nd = g.nested_dissection().unwrap();
        assert_eq!(chosen, postordered(&nd, &g.elimination(&nd).1));
        // Values: −1 off the diagonal (a little less between the two scalars of a block),
        // a dominant diagonal.
        let vals: Vec<f64> = (0..n)
            .flat_map(|j| {
                let rows = &row_idx[col_ptr[j]..col_ptr[j + 1]];
                let d = rows.len() as f64 + 1.5;
                rows.iter().map(move |&i| {
                    if i == j {
                        d + 2.0 * (j % 5) as f64
                    } else {
                        -1.0 / (1.0 + ((i + j) % 3) as f64)
                    }
                })
            })
            .collect();
        let fac = Factoriser::with_blocks(n, &col_ptr, &row_idx, &bounds).unwrap();
        let f = fac.factor(&vals).unwrap();
        let z = fac.selected_inverse(&f).unwrap();
        // S x for the check of a solve, from the upper pattern.
        let mul = |x: &[f64]| {
            let mut y = vec![0.0; n];
            for j in 0..n {
                for (&i, &v) in row_idx[col_ptr[j]..col_ptr[j + 1]]
                    .iter()
                    .zip(&vals[col_ptr[j]..])
                {
                    y[i] += v * x[j];
                    if i != j {
                        y[j] += v * x[i];
                    }
                }
            }
            y
        };
        let mut checked = 0;
        for j in (0..n).step_by(23) {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let col = fac.solve(&f, &e, 1);
            let back = mul(&col);
            assert!(back.iter().zip(&e).all(|(a, b)| (a - b).abs() < 1e-12));
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                let got = z.get(i, j).expect("S's pattern is on the factor's");
                assert!(
                    (got - col[i]).abs() < 1e-13,
                    "({i},{j}) {got} vs {}",
                    col[i]
                );
                checked += 1;
            }
        }
        assert!(checked > 300, "{checked}");
    }
}
