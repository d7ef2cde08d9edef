//! Pairing images to exposure events and finding the clock offset between them
//! (`syncal sync`, `syncal import --match auto|time|position`).
//!
//! The data: images in their sequence order (by their time tag where every image has one,
//! else by natural-sorted name), each with a time tag aᵢ on the camera's clock and/or a
//! projection centre Cᵢ from the AT/SfM model; events with times τⱼ (ascending) on the
//! navigation clock; the trajectory p(t) in the mapping frame ([`track::Track`]). Sought:
//! the offset o with exposure epoch = τⱼ + o, the one-to-one monotone pairing, and how sure
//! it is.
//!
//! 1. **Centres in the mapping frame** (the model's world is the mapping frame, ECEF or a
//!    CRS): each centre gives the epochs t*ᵢ at which the trajectory passes it — the
//!    exposure's own epoch, whatever the camera delay. [`align`] pairs t*ᵢ with τⱼ + o and
//!    finds o in the search windows.
//! 2. **Centres up to a similarity** (an SfM model without georeference): a first pairing
//!    from the time tags (aligned like the epochs, o then being the camera clock's offset)
//!    or, without them, from the index shift d (image k ↔ event k + d) whose similarity fit
//!    of Cₖ onto p(τₖ₊d) leaves the least trimmed residual; the similarity S and o are then
//!    fitted jointly from the pairs, the centres moved by S, and step 1 run on them; twice.
//! 3. **Time tags only**: the tags are aligned with the events; o is not measured (no
//!    geometry), and said so.
//!
//! **The fine offset**: o minimises RSS(o) = Σ |S(Cᵢ) − p(τⱼ + o)|² over the pairs (S the
//! identity in a known frame, else re-fitted for each o), by golden section around the
//! alignment's o, after dropping pairs whose residual exceeds 5 robust σ; σ(o)² = 2 s² /
//! RSS''(o) with s² = RSS / (3N − p), the profile curvature taken numerically.

pub mod align;
pub mod similarity;
pub mod track;

use align::{align, median_of as median, AlignInput, Alignment};
use nalgebra::Vector3;
use similarity::Similarity;
use track::Track;

/// An image as the model gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct SyncImage {
    pub name: String,
    /// Its time tag (s, the events' reference), on the camera's clock.
    pub time_s: Option<f64>,
    /// Its projection centre in the model's world (the mapping frame for a known frame).
    pub centre: Option<Vector3<f64>>,
}

/// An event: its id and time (s).
#[derive(Clone, Debug, PartialEq)]
pub struct SyncEvent {
    pub id: String,
    pub t_s: f64,
}

/// How the model's centres relate to the mapping frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    /// Already in the mapping frame.
    Known,
    /// Up to a 7-parameter similarity, to be fitted.
    Similarity,
}

/// Options of a synchronisation.
#[derive(Clone, Debug, PartialEq)]
pub struct SyncOptions {
    pub placement: Placement,
    /// Offset windows [lo, hi] (s).
    pub windows: Vec<(f64, f64)>,
    /// How far a centre may lie from the trajectory (m).
    pub radius_m: f64,
    /// The track is sparse (an exposure table's own rows): its epochs' errors grow towards
    /// its breaks, so pairs beyond the pairs' spread are admitted ([`align::AlignInput::wide`]).
    pub sparse_track: bool,
}

/// What the signal of the pairing was.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    Centres,
    Times,
}

/// The outcome.
#[derive(Clone, Debug)]
pub struct Synced {
    /// Exposure epoch = event time + offset_s.
    pub offset_s: f64,
    pub sigma_offset_s: Option<f64>,
    /// (image, event, residual m where measured), in sequence order.
    pub pairs: Vec<(usize, usize, Option<f64>)>,
    pub unpaired_images: Vec<usize>,
    pub ambiguous_images: Vec<usize>,
    pub unpaired_events: Vec<usize>,
    pub confidence: f64,
    /// The best alternative of the pairing's offset, and its cost; with the winner's cost.
    pub runner_up: Option<(f64, f64)>,
    pub cost: f64,
    /// The offset of the pairing signal (epochs: o; time tags: the camera clock's).
    pub alignment_offset_s: f64,
    pub curve: Vec<(f64, f64)>,
    pub signal: Signal,
    /// The camera clock's offset from the events' (median a − τ over the pairs).
    pub clock_offset_s: Option<f64>,
    pub similarity: Option<Similarity>,
    /// RMS of the pairs' residuals after the fine fit (m).
    pub rms_m: Option<f64>,
    pub notes: Vec<String>,
}

/// What a whole-hours or leap-seconds offset may mean, to say beside it.
pub fn slip_note(offset_s: f64) -> Option<String> {
    let h = (offset_s / 3600.0).round();
    if h != 0.0 && (offset_s - h * 3600.0).abs() < 2.0 {
        return Some(format!(
            "the offset is {h:+.0} h {:+.3} s: a clock set to another time zone (or local time for UTC)?",
            offset_s - h * 3600.0
        ));
    }
    let s = offset_s.abs().round();
    if (10.0..=19.0).contains(&s) && (offset_s.abs() - s).abs() < 0.5 {
        return Some(format!(
            "the offset is {offset_s:+.3} s, near the {s:.0} s GPS−UTC leap seconds (18 s since 2017): a clock on UTC read as GPS time, or the reverse?"
        ));
    }
    None
}

/// The median interval of the events (s).
fn median_interval(events: &[SyncEvent]) -> f64 {
    median(events.windows(2).map(|w| w[1].t_s - w[0].t_s).collect())
        .filter(|d| *d > 0.0)
        .unwrap_or(1.0)
}

/// Aligns candidate epochs with the events.
fn run_align(
    epochs: &[Vec<f64>],
    events: &[f64],
    windows: &[(f64, f64)],
    sigma_s: f64,
    floor_s: f64,
    wide: bool,
) -> Option<Alignment> {
    align(&AlignInput {
        images: epochs,
        events_s: events,
        windows,
        sigma_s,
        sigma_floor_s: floor_s,
        wide,
    })
}

/// The residual RSS of pairs at offset o (S fixed, or re-fitted): (rss, n, S).
fn rss_at(
    centres: &[Vector3<f64>],
    events: &[f64],
    track: &Track,
    o: f64,
    fit: bool,
    s: &Similarity,
) -> Option<(f64, usize, Similarity)> {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for (c, &t) in centres.iter().zip(events) {
        if let Some((p, _)) = track.state(t + o) {
            x.push(*c);
            y.push(p);
        }
    }
    if x.len() < if fit { 3 } else { 1 } {
        return None;
    }
    let s = if fit { Similarity::fit(&x, &y)? } else { *s };
    let rss = x
        .iter()
        .zip(&y)
        .map(|(a, b)| (s.apply(a) - b).norm_squared())
        .sum();
    Some((rss, x.len(), s))
}

/// The fine offset of the pairs near `o0` (see the module docs): (o, σ(o), S, rms, kept).
#[allow(clippy::type_complexity)]
fn fine_offset(
    centres: &[Vector3<f64>],
    events: &[f64],
    track: &Track,
    o0: f64,
    half_s: f64,
    fit: bool,
) -> Option<(f64, Option<f64>, Similarity, f64, Vec<bool>)> {
    let id = Similarity::identity();
    let mut keep = vec![true; centres.len()];
    let mut result = None;
    for _round in 0..2 {
        let (c, e): (Vec<Vector3<f64>>, Vec<f64>) = centres
            .iter()
            .zip(events)
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|((c, e), _)| (*c, *e))
            .unzip();
        let f = |o: f64| rss_at(&c, &e, track, o, fit, &id).map_or(f64::INFINITY, |r| r.0);
        let (mut a, mut b) = (o0 - half_s, o0 + half_s);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
        let (mut f1, mut f2) = (f(x1), f(x2));
        for _ in 0..80 {
            if f1 < f2 {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - g * (b - a);
                f1 = f(x1);
            } else {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + g * (b - a);
                f2 = f(x2);
            }
        }
        let o = 0.5 * (a + b);
        let (rss, n, s) = rss_at(&c, &e, track, o, fit, &id)?;
        let p = if fit { 8 } else { 1 };
        let dof = (3 * n).saturating_sub(p).max(1) as f64;
        let s2 = rss / dof;
        let h = (half_s * 1e-3).max(1e-4);
        let curv = (f(o + h) - 2.0 * rss + f(o - h)) / (h * h);
        let sigma = (curv > 0.0).then(|| (2.0 * s2 / curv).sqrt());
        // Residuals of every pair at this solution, to drop the wild ones once.
        let res: Vec<f64> = centres
            .iter()
            .zip(events)
            .map(|(c, &t)| {
                track
                    .state(t + o)
                    .map_or(f64::INFINITY, |(p, _)| (s.apply(c) - p).norm())
            })
            .collect();
        let med = median(res.iter().copied().filter(|r| r.is_finite()).collect()).unwrap_or(0.0);
        let limit = (5.0 * 1.4826 * med).max(0.5);
        let rms = (rss / n as f64).sqrt();
        result = Some((o, sigma, s, rms, keep.clone()));
        let next: Vec<bool> = res.iter().map(|r| *r <= limit).collect();
        if next == keep || next.iter().filter(|k| **k).count() < 3 {
            break;
        }
        keep = next;
    }
    result
}

/// The trimmed fit of a similarity from x onto y: refit on the best 60 % twice; with the
/// trimmed mean squared residual (m²).
fn trimmed_fit(x: &[Vector3<f64>], y: &[Vector3<f64>]) -> Option<(Similarity, f64)> {
    let mut s = Similarity::fit(x, y)?;
    let mut cost = f64::INFINITY;
    for _ in 0..2 {
        let mut r: Vec<(f64, usize)> = x
            .iter()
            .zip(y)
            .enumerate()
            .map(|(i, (a, b))| ((s.apply(a) - b).norm_squared(), i))
            .collect();
        r.sort_by(|a, b| a.0.total_cmp(&b.0));
        let k = (r.len() * 3 / 5).max(3);
        cost = r[..k].iter().map(|v| v.0).sum::<f64>() / k as f64;
        let (xs, ys): (Vec<_>, Vec<_>) = r[..k].iter().map(|&(_, i)| (x[i], y[i])).unzip();
        match Similarity::fit(&xs, &ys) {
            Some(t) => s = t,
            None => break,
        }
    }
    Some((s, cost))
}

/// Whether points span a plane (not one line): the second principal spread at least 2 %
/// of the first.
fn spans_a_plane(x: &[Vector3<f64>]) -> bool {
    if x.len() < 3 {
        return false;
    }
    let m = x.iter().sum::<Vector3<f64>>() / x.len() as f64;
    let c = x.iter().fold(nalgebra::Matrix3::zeros(), |c, p| {
        c + (p - m) * (p - m).transpose()
    });
    let mut e: Vec<f64> = c.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| b.total_cmp(a));
    e[0] > 0.0 && e[1] >= 4e-4 * e[0]
}

/// The first similarity of an SfM model without time tags. Chunks of consecutive images
/// (a quarter of the sequence, each spanning a plane) are paired with events by an index
/// shift d (image k ↔ event k + d) and a sub-interval offset δ, their centres fitted onto
/// p(τₖ₊d + δ) (trimmed); a missed trigger or extra event shifts d along the sequence, which
/// a chunk outside it does not see. The best fits are then scored on the whole model by how
/// many moved centres lie within the radius of the track (along-track errors do not count
/// there), ties by the chunk's residual: the distinct ones among the best, each with its
/// chunk's residual RMS (m).
fn similarity_by_index_shift(
    centres: &[Option<Vector3<f64>>],
    events: &[SyncEvent],
    track: &Track,
    radius_m: f64,
) -> Vec<(Similarity, f64)> {
    let known: Vec<(usize, Vector3<f64>)> = centres
        .iter()
        .enumerate()
        .filter_map(|(k, c)| Some((k, (*c)?)))
        .collect();
    let (n, m) = (known.len(), events.len() as i64);
    if n < 3 {
        return Vec::new();
    }
    let interval = median_interval(events);
    let w = (n / 4).clamp(6.min(n), n);
    let per_chunk = w.div_ceil(60).max(1);
    let starts: Vec<usize> = (0..=n - w).step_by((w / 2).max(1)).collect();
    let mut fits: Vec<(f64, Similarity)> = Vec::new();
    for &a in &starts {
        let chunk: Vec<(usize, Vector3<f64>)> =
            known[a..a + w].iter().step_by(per_chunk).copied().collect();
        if !spans_a_plane(&chunk.iter().map(|c| c.1).collect::<Vec<_>>()) {
            continue;
        }
        let k0 = chunk[0].0 as i64;
        for d in -k0..=(m - 1 - k0) {
            for q in -8..=8 {
                let delta = q as f64 * interval / 8.0;
                let (x, y): (Vec<Vector3<f64>>, Vec<Vector3<f64>>) = chunk
                    .iter()
                    .filter_map(|&(k, c)| {
                        let j = usize::try_from(k as i64 + d).ok()?;
                        let (p, _) = track.state(events.get(j)?.t_s + delta)?;
                        Some((c, p))
                    })
                    .unzip();
                if x.len() * 4 < chunk.len() * 3 {
                    continue;
                }
                if let Some((s, cost)) = trimmed_fit(&x, &y) {
                    fits.push((cost, s));
                }
            }
        }
    }
    fits.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The 32 best distinct fits: a grid of strips fits a chunk shifted by a strip or a photo
    // as well as in place, so distinct means another rotation, scale or place of the block.
    let centroid = known.iter().map(|c| c.1).sum::<Vector3<f64>>() / n as f64;
    let same = |s: &Similarity, t: &Similarity| {
        let turn = (s.rotation.transpose() * t.rotation).trace();
        turn > 1.0 + 2.0 * 5f64.to_radians().cos()
            && (s.scale / t.scale - 1.0).abs() < 0.05
            && (s.apply(&centroid) - t.apply(&centroid)).norm() < radius_m
    };
    let mut distinct: Vec<(f64, Similarity)> = Vec::new();
    for (cost, s) in fits {
        if distinct.len() == 32 {
            break;
        }
        if !distinct.iter().any(|(_, t)| same(&s, t)) {
            distinct.push((cost, s));
        }
    }
    let sample: Vec<Vector3<f64>> = known.iter().step_by(n.div_ceil(200)).map(|c| c.1).collect();
    let mut scored: Vec<(usize, f64, Similarity)> = distinct
        .into_iter()
        .map(|(cost, s)| {
            let r = radius_m.max(3.0 * cost.sqrt());
            let on = sample
                .iter()
                .filter(|c| {
                    track
                        .epochs_near(&s.apply(c), r)
                        .iter()
                        .any(|p| p.distance_m <= r)
                })
                .count();
            (on, cost, s)
        })
        .collect();
    scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.total_cmp(&b.1)));
    // The block's symmetries (a grid turned half a turn, shifted by a strip) put most
    // centres on the track as well; the pairing tells them apart.
    scored
        .into_iter()
        .filter(|(on, _, _)| on * 2 >= sample.len())
        .take(HYPOTHESES)
        .map(|(_, cost, s)| (s, cost.sqrt()))
        .collect()
}

/// How many first similarities are carried to the pairing.
const HYPOTHESES: usize = 6;

/// The similarity and offset of a first pairing, by a grid over the windows then the fine fit.
fn similarity_of_pairs(
    images: &[SyncImage],
    events: &[SyncEvent],
    pairs: &[(usize, usize)],
    track: &Track,
    windows: &[(f64, f64)],
    step_s: f64,
) -> Option<(f64, Similarity, f64)> {
    let every = pairs.len().div_ceil(200).max(1);
    let (c, e): (Vec<Vector3<f64>>, Vec<f64>) = pairs
        .iter()
        .step_by(every)
        .filter_map(|&(i, j)| Some((images[i].centre?, events[j].t_s)))
        .unzip();
    let id = Similarity::identity();
    let mut best: Option<(f64, f64)> = None;
    for &(lo, hi) in windows {
        let count = ((hi - lo) / step_s).ceil().min(20_000.0) as usize;
        let h = (hi - lo) / count.max(1) as f64;
        for k in 0..=count {
            let o = lo + k as f64 * h;
            if let Some((rss, n, _)) = rss_at(&c, &e, track, o, true, &id) {
                if n * 2 < c.len() {
                    continue;
                }
                let mean = rss / n as f64;
                if best.is_none_or(|(m, _)| mean < m) {
                    best = Some((mean, o));
                }
            }
        }
    }
    let (_, o) = best?;
    let (c, e): (Vec<Vector3<f64>>, Vec<f64>) = pairs
        .iter()
        .filter_map(|&(i, j)| Some((images[i].centre?, events[j].t_s)))
        .unzip();
    let (o, _, s, rms, _) = fine_offset(&c, &e, track, o, step_s, true)?;
    Some((o, s, rms))
}

/// The similarity that places the model's centres on the track, from a first one (and its
/// residual RMS, m): three times, move the centres, pair by their epochs, refit. With its
/// residual RMS (m), and the last pairing's number of pairs and cost.
fn place_by_similarity(
    images: &[SyncImage],
    events: &[SyncEvent],
    start: (Similarity, f64),
    track: &Track,
    opts: &SyncOptions,
    interval: f64,
) -> Result<(Similarity, f64, usize, f64), String> {
    let ev_t: Vec<f64> = events.iter().map(|e| e.t_s).collect();
    let sigma_geo = geometric_sigma_s(interval);
    let (mut s, mut rms) = start;
    let (mut paired, mut cost) = (0, f64::INFINITY);
    for _ in 0..3 {
        let moved: Vec<Vec<f64>> = images
            .iter()
            .map(|i| {
                i.centre.map_or(Vec::new(), |c| {
                    track
                        .epochs_near(&s.apply(&c), opts.radius_m.max(3.0 * rms))
                        .iter()
                        .map(|p| p.t_s)
                        .collect()
                })
            })
            .collect();
        let a = run_align(
            &moved,
            &ev_t,
            &opts.windows,
            sigma_geo,
            1e-3,
            opts.sparse_track,
        )
        .ok_or("the similarity-placed centres pair with no event")?;
        (paired, cost) = (a.pairs.len(), a.cost);
        let (c, e): (Vec<Vector3<f64>>, Vec<f64>) = a
            .pairs
            .iter()
            .filter_map(|p| Some((images[p.image].centre?, ev_t[p.event])))
            .unzip();
        let (_, _, s2, rms2, _) =
            fine_offset(&c, &e, track, a.offset_s, (interval / 4.0).max(0.05), true)
                .ok_or("the similarity fit failed on the pairs")?;
        s = s2;
        rms = rms2;
    }
    Ok((s, rms, paired, cost))
}

/// Of the first similarities, the one whose placement pairs the most images (then at the
/// least cost), placed ([`place_by_similarity`]).
fn best_placement(
    images: &[SyncImage],
    events: &[SyncEvent],
    starts: Vec<(Similarity, f64)>,
    track: &Track,
    opts: &SyncOptions,
    interval: f64,
) -> Result<(Similarity, f64), String> {
    let mut best: Option<(usize, f64, Similarity, f64)> = None;
    let mut last_error =
        String::from("no index shift of the images against the events gives a similarity fit");
    for start in starts {
        match place_by_similarity(images, events, start, track, opts, interval) {
            Ok((s, rms, paired, cost)) => {
                if best.is_none_or(|b| paired > b.0 || (paired == b.0 && cost < b.1)) {
                    best = Some((paired, cost, s, rms));
                }
            }
            Err(e) => last_error = e,
        }
    }
    best.map(|(_, _, s, rms)| (s, rms)).ok_or(last_error)
}

/// Pairs images with events (see the module docs).
pub fn synchronise(
    images: &[SyncImage],
    events: &[SyncEvent],
    track: &Track,
    opts: &SyncOptions,
) -> Result<Synced, String> {
    if images
        .iter()
        .all(|i| i.time_s.is_none() && i.centre.is_none())
    {
        return Err("the model's images carry neither a time nor a projection centre: nothing to pair them by".into());
    }
    let ev_t: Vec<f64> = events.iter().map(|e| e.t_s).collect();
    let interval = median_interval(events);
    let mut notes = Vec::new();
    let has_centres = images.iter().any(|i| i.centre.is_some());
    let has_times = images.iter().any(|i| i.time_s.is_some());
    let sigma_geo = geometric_sigma_s(interval);
    // Time tags: whole seconds are a 1 s resolution.
    let whole = images
        .iter()
        .filter_map(|i| i.time_s)
        .all(|t| (t - t.round()).abs() < 1e-6);
    let (sigma_t, floor_t) = if whole { (0.3, 0.3) } else { (sigma_geo, 1e-3) };
    let time_epochs: Vec<Vec<f64>> = images
        .iter()
        .map(|i| i.time_s.into_iter().collect())
        .collect();
    let by_times = || {
        run_align(&time_epochs, &ev_t, &opts.windows, sigma_t, floor_t, false).ok_or_else(|| {
            format!(
                "no offset within the search ({}) pairs any image's time with an event",
                windows_text(&opts.windows)
            )
        })
    };
    let mut similarity = None;
    let centres: Vec<Option<Vector3<f64>>> = match (opts.placement, has_centres) {
        (_, false) => vec![None; images.len()],
        (Placement::Known, true) => images.iter().map(|i| i.centre).collect(),
        (Placement::Similarity, true) => {
            let starts = if has_times {
                let first: Vec<(usize, usize)> = by_times()?
                    .pairs
                    .iter()
                    .map(|p| (p.image, p.event))
                    .collect();
                similarity_of_pairs(
                    images,
                    events,
                    &first,
                    track,
                    &opts.windows,
                    (interval / 4.0).max(0.01),
                )
                .map(|(_, s, rms)| vec![(s, rms)])
                .ok_or("the model's centres and the trajectory admit no similarity fit")?
            } else {
                let c: Vec<_> = images.iter().map(|i| i.centre).collect();
                let n = c.iter().flatten().count();
                if n < 6 || events.len() < 6 {
                    return Err(format!(
                        "{n} images with centres and {} events: fitting a similarity without image times needs at least 6 of each (give --model-frame, or the images' times)",
                        events.len()
                    ));
                }
                similarity_by_index_shift(&c, events, track, opts.radius_m)
            };
            let (s, rms) = best_placement(images, events, starts, track, opts, interval)?;
            similarity = Some(s);
            notes.push(format!(
                "the model's world placed by a fitted similarity: scale {:.6}, residual RMS {rms:.3} m",
                s.scale
            ));
            images
                .iter()
                .map(|i| i.centre.map(|c| s.apply(&c)))
                .collect()
        }
    };
    let (alignment, signal) = if has_centres {
        let epochs: Vec<Vec<f64>> = centres
            .iter()
            .map(|c| {
                c.map_or(Vec::new(), |c| {
                    track
                        .epochs_near(&c, opts.radius_m)
                        .iter()
                        .map(|p| p.t_s)
                        .collect()
                })
            })
            .collect();
        if epochs.iter().all(|e| e.is_empty()) {
            return Err(format!(
                "no image centre lies within {} m of the trajectory: is the model's frame right (--model-frame)?",
                opts.radius_m
            ));
        }
        let a = run_align(&epochs, &ev_t, &opts.windows, sigma_geo, 1e-3, opts.sparse_track).ok_or_else(|| {
            format!(
                "no offset within the search ({}) pairs the images' epochs on the trajectory with the events",
                windows_text(&opts.windows)
            )
        })?;
        (a, Signal::Centres)
    } else {
        (by_times()?, Signal::Times)
    };
    let clock_offset_s = clock_offset(&alignment, images, &ev_t);
    let (offset_s, sigma_offset_s, rms_m, residuals) = if has_centres {
        let (o, sig, rms, res) = fine_of_alignment(&alignment, &centres, &ev_t, track)?;
        (o, sig, Some(rms), res)
    } else {
        notes.push("the images carry no centres: the pairing is by their time tags, and the offset of the exposures from the events is not measured (0 used)".into());
        (0.0, None, None, vec![None; alignment.pairs.len()])
    };
    if let Some(n) = slip_note(offset_s) {
        notes.push(n);
    }
    if let Some(n) = clock_offset_s.and_then(slip_note) {
        notes.push(format!("camera clock: {n}"));
    }
    let paired: std::collections::BTreeSet<usize> =
        alignment.pairs.iter().map(|p| p.image).collect();
    let used: std::collections::BTreeSet<usize> = alignment.pairs.iter().map(|p| p.event).collect();
    Ok(Synced {
        offset_s,
        sigma_offset_s,
        pairs: alignment
            .pairs
            .iter()
            .zip(residuals)
            .map(|(p, r)| (p.image, p.event, r))
            .collect(),
        unpaired_images: (0..images.len()).filter(|i| !paired.contains(i)).collect(),
        ambiguous_images: alignment.ambiguous.clone(),
        unpaired_events: (0..events.len()).filter(|j| !used.contains(j)).collect(),
        confidence: alignment.confidence,
        runner_up: alignment.runner_up,
        cost: alignment.cost,
        alignment_offset_s: alignment.offset_s,
        curve: alignment.curve,
        signal,
        clock_offset_s,
        similarity,
        rms_m,
        notes,
    })
}

/// The camera clock's offset: the median image time − event time of the pairs (None
/// without times).
fn clock_offset(alignment: &Alignment, images: &[SyncImage], ev_t: &[f64]) -> Option<f64> {
    median(
        alignment
            .pairs
            .iter()
            .filter_map(|p| Some(images[p.image].time_s? - ev_t[p.event]))
            .collect(),
    )
}

/// The σ (s) of an epoch read off the track from a centre: an eighth of the event
/// interval, at most 0.1 s.
fn geometric_sigma_s(interval_s: f64) -> f64 {
    (interval_s / 8.0).min(0.1)
}

/// The fine offset of the alignment's pairs (centres against the track), its σ, the
/// residual RMS (m) and each pair's residual (m).
#[allow(clippy::type_complexity)]
fn fine_of_alignment(
    alignment: &Alignment,
    centres: &[Option<Vector3<f64>>],
    ev_t: &[f64],
    track: &Track,
) -> Result<(f64, Option<f64>, f64, Vec<Option<f64>>), String> {
    let (c, e): (Vec<Vector3<f64>>, Vec<f64>) = alignment
        .pairs
        .iter()
        .filter_map(|p| Some((centres[p.image]?, ev_t[p.event])))
        .unzip();
    let half = (GATE_HALF * alignment.sigma_s).max(0.02);
    let (o, sig, _, rms, _) = fine_offset(&c, &e, track, alignment.offset_s, half, false)
        .ok_or("the offset fit failed on the pairs")?;
    let res = alignment
        .pairs
        .iter()
        .map(|p| {
            centres[p.image]
                .and_then(|c| track.state(ev_t[p.event] + o).map(|(q, _)| (c - q).norm()))
        })
        .collect();
    Ok((o, sig, rms, res))
}

/// The fine fit's half bracket, in the alignment's σ.
const GATE_HALF: f64 = 3.0;

fn windows_text(w: &[(f64, f64)]) -> String {
    match w {
        [(lo, hi)] => format!("{lo:+} to {hi:+} s"),
        _ => format!(
            "{} windows, {:+} to {:+} s",
            w.len(),
            w.iter().map(|x| x.0).fold(f64::INFINITY, f64::min),
            w.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max)
        ),
    }
}

/// The search windows: ±max around zero, and (`hours`) around every whole hour up to ±14 h.
pub fn windows(max_offset_s: f64, hours: bool) -> Vec<(f64, f64)> {
    let mut w = vec![(-max_offset_s, max_offset_s)];
    if hours {
        for h in (-14i32..=14).filter(|h| *h != 0) {
            let c = h as f64 * 3600.0;
            if c.abs() > max_offset_s {
                w.push((c - max_offset_s, c + max_offset_s));
            }
        }
    }
    w
}
