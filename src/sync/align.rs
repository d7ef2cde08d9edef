//! Monotone one-to-one alignment of images to events up to an unknown constant offset.
//!
//! Each image i (in its sequence order: its time, else its natural-sorted name) carries one
//! or more candidate epochs aᵢₖ (s): its own time tag, or the epochs at which the trajectory
//! passes its projection centre ([`super::track::Track::epochs_near`]). Events j carry their
//! time τⱼ, sorted. For an offset o, a pair (i, j) has the residual rᵢⱼ = minₖ aᵢₖ − (τⱼ + o)
//! and costs rᵢⱼ²/σ² when |rᵢⱼ| ≤ gσ (the gate, g = 3); an unpaired image costs g²; an
//! unpaired event costs nothing (a logger may have many more events than the model images).
//! The pairing is the monotone one (events strictly increasing along the image sequence)
//! of least total cost C(o), found by dynamic programming over both ordered sequences:
//!
//! ```text
//! D(i, j) = c(i, j) + g²·i + min( 0, min_{k < i, j' < j} D(k, j') − g²·(k + 1) )
//! C(o)    = min( g²·n, min_{i, j} D(i, j) + g²·(n − 1 − i) )
//! ```
//!
//! with the inner minimum kept in a Fenwick tree of prefix minima over the event index, so
//! one C(o) costs O(P log m) for the P candidate pairs inside the gate — a band, never an
//! n × m matrix.
//!
//! **The offset** is searched where the differences aᵢₖ − τⱼ of a sample of images cluster
//! (within the search windows): every cluster is a candidate, scored by its C(o); the best is
//! refined (o ← o + median r over its pairs, σ ← 1.4826·MAD, floored) and every candidate
//! re-scored with the final σ. The runner-up is the best candidate further than gσ from the
//! winner, and the confidence is the posterior odds of the two under the same Gaussian
//! model, 1 / (1 + exp(−(C_runner − C_best)/2)): 0.5 is a coin toss, one image's worth of
//! margin (≈ g² = 9) gives 0.99.
//!
//! The final pairing at the found offset admits pairs beyond the gate, at a cost just under
//! g²: out to 3·g·σ (a centre in the tail of the model's errors), and with `wide` out to the
//! first gate g·σ₀ (the σ searched with: a strip's last photo, its centre read off a sparse
//! track's extrapolation). Such an image is paired when no pairing fits it better. A paired image with a free event (within that gate) whose cost
//! is within 1 of its own is ambiguous: it is listed and left out.

/// What an alignment is asked.
#[derive(Clone, Debug)]
pub struct AlignInput<'a> {
    /// Per image, in sequence order: its candidate epochs (s).
    pub images: &'a [Vec<f64>],
    /// Event times (s, the same reference), ascending.
    pub events_s: &'a [f64],
    /// Offset windows [lo, hi] (s) to search.
    pub windows: &'a [(f64, f64)],
    /// σ of a pair's residual to start from (s).
    pub sigma_s: f64,
    /// The smallest σ the refinement may reach (s): the resolution of the epochs.
    pub sigma_floor_s: f64,
    /// Admit pairs beyond the pairs' spread out to the first gate (g·σ₀): for epochs whose
    /// errors are not all alike (read off a sparse track, extrapolated at a strip's end).
    pub wide: bool,
}

/// One image paired to one event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    pub image: usize,
    pub event: usize,
    /// a − (τ + o) (s).
    pub residual_s: f64,
}

/// The outcome of an alignment.
#[derive(Clone, Debug, PartialEq)]
pub struct Alignment {
    pub offset_s: f64,
    /// σ of a pair's residual (s), from the pairs' spread.
    pub sigma_s: f64,
    pub pairs: Vec<Pair>,
    /// Images paired to an event that a free event fits as well (left out of `pairs`).
    pub ambiguous: Vec<usize>,
    pub cost: f64,
    /// The best alternative offset and its cost.
    pub runner_up: Option<(f64, f64)>,
    pub confidence: f64,
    /// Every candidate offset with its cost (ascending offset): the evidence.
    pub curve: Vec<(f64, f64)>,
}

/// The gate, in σ.
pub const GATE: f64 = 3.0;
const MAX_SAMPLE: usize = 400;
const MAX_CANDIDATES: usize = 24;

/// Prefix minima over event indices with the entry that holds them.
struct Fenwick {
    tree: Vec<(f64, usize)>,
}

impl Fenwick {
    fn new(n: usize) -> Self {
        Fenwick {
            tree: vec![(f64::INFINITY, usize::MAX); n + 1],
        }
    }
    /// Offers `v` (with `who`) at index j.
    fn offer(&mut self, j: usize, v: f64, who: usize) {
        let mut k = j + 1;
        while k < self.tree.len() {
            if v < self.tree[k].0 {
                self.tree[k] = (v, who);
            }
            k += k & k.wrapping_neg();
        }
    }
    /// The minimum over indices < j.
    fn below(&self, j: usize) -> (f64, usize) {
        let mut best = (f64::INFINITY, usize::MAX);
        let mut k = j;
        while k > 0 {
            if self.tree[k].0 < best.0 {
                best = self.tree[k];
            }
            k &= k - 1;
        }
        best
    }
}

/// The events within the gate of image epochs at offset o: (event, residual).
fn gated(epochs: &[f64], events: &[f64], o: f64, gate_s: f64) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = Vec::new();
    for &a in epochs {
        let t = a - o;
        let lo = events.partition_point(|&e| e < t - gate_s);
        for (j, &e) in events.iter().enumerate().skip(lo) {
            if e > t + gate_s {
                break;
            }
            let r = a - (e + o);
            match out.iter_mut().find(|(k, _)| *k == j) {
                Some(x) if r.abs() < x.1.abs() => x.1 = r,
                Some(_) => {}
                None => out.push((j, r)),
            }
        }
    }
    out.sort_by_key(|x| x.0);
    out
}

/// The least-cost monotone pairing at offset o: (cost, pairs).
pub fn pair_at(images: &[Vec<f64>], events: &[f64], o: f64, sigma_s: f64) -> (f64, Vec<Pair>) {
    pair_within(images, events, o, sigma_s, GATE * sigma_s)
}

/// [`pair_at`] admitting pairs out to `admit_s` (≥ the gate), those beyond the gate at a
/// cost just under an unpaired image's: an image the spread of the others would leave out is
/// still paired when no pairing fits it better.
fn pair_within(
    images: &[Vec<f64>],
    events: &[f64],
    o: f64,
    sigma_s: f64,
    admit_s: f64,
) -> (f64, Vec<Pair>) {
    let g2 = GATE * GATE;
    let gate_s = admit_s.max(GATE * sigma_s);
    let n = images.len();
    // Nodes: (image, event, residual, cost, predecessor node).
    let mut nodes: Vec<(usize, usize, f64, f64, usize)> = Vec::new();
    let mut tree = Fenwick::new(events.len());
    let mut best_end = (g2 * n as f64, usize::MAX);
    for (i, epochs) in images.iter().enumerate() {
        let first = nodes.len();
        for (j, r) in gated(epochs, events, o, gate_s) {
            let c = (r / sigma_s).powi(2).min(0.99 * g2);
            let (h, who) = tree.below(j);
            let (prev, pred) = if h < 0.0 { (h, who) } else { (0.0, usize::MAX) };
            let d = c + g2 * i as f64 + prev;
            nodes.push((i, j, r, d, pred));
        }
        for (k, &(_, j, _, d, _)) in nodes.iter().enumerate().skip(first) {
            tree.offer(j, d - g2 * (i + 1) as f64, k);
            let end = d + g2 * (n - 1 - i) as f64;
            if end < best_end.0 {
                best_end = (end, k);
            }
        }
    }
    let mut pairs = Vec::new();
    let mut k = best_end.1;
    while k != usize::MAX {
        let (i, j, r, _, pred) = nodes[k];
        pairs.push(Pair {
            image: i,
            event: j,
            residual_s: r,
        });
        k = pred;
    }
    pairs.reverse();
    (best_end.0, pairs)
}

/// The median (None for none).
pub fn median_of(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    })
}

/// The median (0 for none).
fn median(v: &mut [f64]) -> f64 {
    median_of(v.to_vec()).unwrap_or(0.0)
}

/// Candidate offsets: the centres of the densest clusters of aᵢₖ − τⱼ in the windows.
fn candidates(input: &AlignInput, width_s: f64) -> Vec<f64> {
    let n = input.images.len();
    let step = n.div_ceil(MAX_SAMPLE).max(1);
    let mut d: Vec<f64> = Vec::new();
    for epochs in input.images.iter().step_by(step) {
        for &a in epochs {
            for &(lo, hi) in input.windows {
                let from = input.events_s.partition_point(|&e| e < a - hi);
                for &e in input.events_s[from..].iter() {
                    if e > a - lo {
                        break;
                    }
                    d.push(a - e);
                }
            }
        }
    }
    d.sort_by(f64::total_cmp);
    // Window counts by two pointers, then greedy picks with suppression.
    let mut counted: Vec<(usize, usize, usize)> = Vec::with_capacity(d.len());
    let mut hi = 0;
    for lo in 0..d.len() {
        while hi < d.len() && d[hi] < d[lo] + width_s {
            hi += 1;
        }
        counted.push((hi - lo, lo, hi));
    }
    counted.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    let sep = GATE * width_s;
    let mut picks: Vec<f64> = Vec::new();
    for (_, lo, hi) in counted {
        let mut w = d[lo..hi].to_vec();
        let c = median(&mut w);
        if picks.iter().all(|p| (p - c).abs() > sep) {
            picks.push(c);
            if picks.len() == MAX_CANDIDATES {
                break;
            }
        }
    }
    picks
}

/// Refines an offset and σ from its pairs: (offset, σ, cost, pairs).
fn refine(input: &AlignInput, mut o: f64, mut sigma: f64) -> (f64, f64, f64, Vec<Pair>) {
    let (mut cost, mut pairs) = pair_at(input.images, input.events_s, o, sigma);
    for _ in 0..4 {
        if pairs.is_empty() {
            break;
        }
        let mut r: Vec<f64> = pairs.iter().map(|p| p.residual_s).collect();
        let shift = median(&mut r);
        let mut dev: Vec<f64> = r.iter().map(|x| (x - shift).abs()).collect();
        let mad = 1.4826 * median(&mut dev);
        o += shift;
        // The spread of the pairs, not below the epochs' resolution, and not above the
        // σ searched with (a wide gate would admit neighbouring events).
        sigma = mad.max(input.sigma_floor_s).min(sigma);
        let (c, p) = pair_at(input.images, input.events_s, o, sigma);
        cost = c;
        pairs = p;
    }
    (o, sigma, cost, pairs)
}

/// Aligns (see the module docs); `None` when no offset pairs anything.
pub fn align(input: &AlignInput) -> Option<Alignment> {
    let sigma0 = input.sigma_s.max(input.sigma_floor_s);
    let cands = candidates(input, 2.0 * sigma0);
    if cands.is_empty() {
        return None;
    }
    let scored: Vec<(f64, f64)> = cands
        .iter()
        .map(|&o| (o, pair_at(input.images, input.events_s, o, sigma0).0))
        .collect();
    let &(o0, _) = scored.iter().min_by(|a, b| a.1.total_cmp(&b.1))?;
    let (offset_s, sigma_s, cost, pairs) = refine(input, o0, sigma0);
    if pairs.is_empty() {
        return None;
    }
    // Every other candidate at the final σ, each moved to its own pairs' median.
    let mut curve: Vec<(f64, f64)> = cands
        .iter()
        .filter(|&&o| (o - o0).abs() > 1e-12)
        .map(|&o| {
            let (_, p) = pair_at(input.images, input.events_s, o, sigma0);
            let mut r: Vec<f64> = p.iter().map(|p| p.residual_s).collect();
            let o = o + median(&mut r);
            (o, pair_at(input.images, input.events_s, o, sigma_s).0)
        })
        .collect();
    let runner_up = curve
        .iter()
        .filter(|(o, _)| (o - offset_s).abs() > GATE * sigma0)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .copied();
    curve.push((offset_s, cost));
    curve.sort_by(|a, b| a.0.total_cmp(&b.0));
    let confidence = match runner_up {
        Some((_, c)) => 1.0 / (1.0 + (-(c - cost) / 2.0).exp()),
        None => 1.0,
    };
    // The pairs at the found offset, out to the search's gate: the spread of the pairs sets
    // σ, but an image beyond 3σ with no better event is still its event's.
    let admit_s = if input.wide {
        GATE * sigma0
    } else {
        (3.0 * GATE * sigma_s).min(GATE * sigma0)
    };
    let (_, pairs) = pair_within(input.images, input.events_s, offset_s, sigma_s, admit_s);
    // Ambiguous: a free event fits as well as the chosen one.
    let used: std::collections::BTreeSet<usize> = pairs.iter().map(|p| p.event).collect();
    let mut ambiguous = Vec::new();
    let mut kept = Vec::new();
    for p in pairs {
        let own = (p.residual_s / sigma_s).powi(2);
        let rival = gated(&input.images[p.image], input.events_s, offset_s, admit_s)
            .into_iter()
            .any(|(j, r)| !used.contains(&j) && (r / sigma_s).powi(2) - own < 1.0);
        if rival {
            ambiguous.push(p.image);
        } else {
            kept.push(p);
        }
    }
    Some(Alignment {
        offset_s,
        sigma_s,
        pairs: kept,
        ambiguous,
        cost,
        runner_up,
        confidence,
        curve,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Events every ~1 s in strips with pauses; the images are the events shifted by `o`,
    /// with some events missing (missed images) and some extra events.
    fn mission(o: f64) -> (Vec<Vec<f64>>, Vec<f64>, Vec<usize>) {
        let mut t = 1000.0;
        let mut truth = Vec::new();
        for strip in 0..6 {
            for k in 0..30 {
                truth.push(t);
                t += 1.0 + 0.05 * ((k * 7 + strip * 3) % 5) as f64;
            }
            t += 40.0 + 3.0 * strip as f64;
        }
        // Images: every true exposure, jittered by ±5 ms.
        let images: Vec<Vec<f64>> = truth
            .iter()
            .enumerate()
            .map(|(k, &e)| vec![e + o + 0.005 * (((k * 13) % 7) as f64 - 3.0) / 3.0])
            .collect();
        // Events: three missed, two extra.
        let missed = [17usize, 64, 150];
        let mut events: Vec<f64> = truth
            .iter()
            .enumerate()
            .filter(|(k, _)| !missed.contains(k))
            .map(|(_, &e)| e)
            .collect();
        events.push(truth[40] + 0.47);
        events.push(truth[100] + 0.61);
        events.sort_by(f64::total_cmp);
        (images, events, missed.to_vec())
    }

    #[test]
    fn finds_the_offset_and_the_pairs_with_missed_and_extra_events() {
        for o in [18.0, 47.3, -10_800.0 + 0.25] {
            let (images, events, missed) = mission(o);
            let windows = [(o - 120.0, o + 120.0)];
            let a = align(&AlignInput {
                images: &images,
                events_s: &events,
                windows: &windows,
                sigma_s: 0.05,
                sigma_floor_s: 0.001,
                wide: false,
            })
            .unwrap();
            assert!((a.offset_s - o).abs() < 0.003, "{o}: {}", a.offset_s);
            assert_eq!(a.pairs.len(), images.len() - missed.len(), "{o}");
            // Each image paired to the event at its own time.
            for p in &a.pairs {
                assert!((images[p.image][0] - o - events[p.event]).abs() < 0.01);
            }
            assert!(a.ambiguous.is_empty());
            assert!(a.confidence > 0.999, "{o}: {}", a.confidence);
            let (ro, rc) = a.runner_up.unwrap();
            assert!((ro - o).abs() > 0.1 && rc > a.cost + 20.0, "{ro} {rc}");
        }
    }

    #[test]
    fn a_periodic_sequence_without_structure_is_a_coin_toss() {
        // One strip, exactly periodic: a shift by one interval fits as well but for the end.
        let events: Vec<f64> = (0..50).map(|k| k as f64).collect();
        let images: Vec<Vec<f64>> = (0..50).map(|k| vec![k as f64 + 5.0]).collect();
        let events_more: Vec<f64> = (-3..53).map(|k| k as f64).collect();
        let a = align(&AlignInput {
            images: &images,
            events_s: &events_more,
            windows: &[(-10.0, 10.0)],
            sigma_s: 0.05,
            sigma_floor_s: 0.01,
            wide: false,
        })
        .unwrap();
        assert!(a.confidence < 0.6, "{}", a.confidence);
        // With the sequence's real ends the true offset wins.
        let a = align(&AlignInput {
            images: &images,
            events_s: &events,
            windows: &[(-10.0, 10.0)],
            sigma_s: 0.05,
            sigma_floor_s: 0.01,
            wide: false,
        })
        .unwrap();
        assert!((a.offset_s - 5.0).abs() < 1e-9 && a.pairs.len() == 50);
    }

    #[test]
    fn the_pairing_is_monotone_and_leaves_out_what_does_not_fit() {
        // Image 2 lies between events; image 3 and 4 would both like event 3.
        let images = vec![
            vec![0.0],
            vec![1.0],
            vec![1.5],
            vec![3.0],
            vec![3.01],
            vec![4.0],
        ];
        let events = vec![0.0, 1.0, 2.0, 3.0, 4.0];
        let (cost, pairs) = pair_at(&images, &events, 0.0, 0.01);
        let got: Vec<(usize, usize)> = pairs.iter().map(|p| (p.image, p.event)).collect();
        assert_eq!(got, vec![(0, 0), (1, 1), (3, 3), (5, 4)]);
        assert!((cost - (2.0 * 9.0)).abs() < 1e-9, "{cost}");
        // Events in the right order only: no crossing pairs.
        let images = vec![vec![2.0], vec![1.0]];
        let (_, pairs) = pair_at(&images, &[1.0, 2.0], 0.0, 0.01);
        assert_eq!(pairs.len(), 1);
    }
}
