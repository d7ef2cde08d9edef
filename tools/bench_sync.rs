//! Pairing speed of `syncal sync`'s engine ([`syncal::sync::synchronise`]): a block of
//! 10,000 images (100 strips of 100, one photo a second at 50 m/s, strips 200 m apart joined
//! by 30 s turns) against 10,500 events (100 missed triggers, 600 extra events at random
//! times), the camera's events 47.3 s off the exposures, searched over ±120 s. Signals:
//! centres in the mapping frame, image time tags, both, and centres in an unknown similarity
//! frame (fitted). Prints the time of each run and how many pairs are the truth's.
//!
//! Run: `cargo run --release --example bench_sync [-- IMAGES]`
//! Prints figures; asserts nothing about time.

use nalgebra::Vector3;
use std::time::Instant;
use syncal::sync::track::Track;
use syncal::sync::{synchronise, windows, Placement, SyncEvent, SyncImage, SyncOptions};

/// A small deterministic generator (xorshift64*): the same block every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let (u, v) = (self.next().max(1e-300), self.next());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

const SPEED_MPS: f64 = 50.0;
const STRIP_SPACING_M: f64 = 200.0;

/// The racetrack-of-strips trajectory: position and velocity at t (s) for strips of
/// `strip_s` seconds joined by half-circle turns of `turn_s`.
fn state(t: f64, strip_s: f64, turn_s: f64) -> (Vector3<f64>, Vector3<f64>) {
    let period = strip_s + turn_s;
    let k = (t / period).floor();
    let s = t - k * period;
    let dir = if (k as i64) % 2 == 0 { 1.0 } else { -1.0 };
    let y0 = k * STRIP_SPACING_M;
    let length = strip_s * SPEED_MPS;
    let x_start = if dir > 0.0 { 0.0 } else { length };
    if s <= strip_s {
        (
            Vector3::new(x_start + dir * SPEED_MPS * s, y0, 1000.0),
            Vector3::new(dir * SPEED_MPS, 0.0, 0.0),
        )
    } else {
        let r = STRIP_SPACING_M / 2.0;
        let a = (s - strip_s) / turn_s * std::f64::consts::PI;
        let w = std::f64::consts::PI / turn_s;
        let cx = if dir > 0.0 { length } else { 0.0 };
        (
            Vector3::new(cx + dir * r * a.sin(), y0 + r - r * a.cos(), 1000.0),
            Vector3::new(dir * r * w * a.cos(), r * w * a.sin(), 0.0),
        )
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(10_000);
    let per_strip = 100usize.min(n);
    let strips = n.div_ceil(per_strip);
    let (strip_s, turn_s) = (per_strip as f64, 30.0);
    let clock_s = 47.3;
    let mut rng = Rng(0x5eed_1234_abcd_ef01);
    // The trajectory at 10 Hz from 200 s before the first exposure to 200 s after the last.
    let span_s = strips as f64 * (strip_s + turn_s);
    let (mut tt, mut pp, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    let mut t = -200.0;
    while t <= span_s + 200.0 {
        let (p, v) = state(t.max(0.0), strip_s, turn_s);
        tt.push(t);
        pp.push(p);
        vv.push(v);
        t += 0.1;
    }
    // Exposures: one a second along each strip; 1 % not logged; 600 extra events.
    let mut images = Vec::with_capacity(n);
    let mut truth_events = Vec::new();
    let mut events: Vec<(f64, Option<usize>)> = Vec::new();
    for k in 0..n {
        let (strip, i) = (k / per_strip, k % per_strip);
        let t_exp = strip as f64 * (strip_s + turn_s) + i as f64 + 0.5;
        let (p, _) = state(t_exp, strip_s, turn_s);
        let noise = Vector3::new(rng.gauss(), rng.gauss(), rng.gauss()) * 0.1;
        images.push(SyncImage {
            name: format!("IMG_{k:05}.jpg"),
            time_s: Some(t_exp + 3600.0 + 0.002 * rng.gauss()),
            centre: Some(p + noise),
        });
        if rng.next() >= 0.01 {
            events.push((t_exp + clock_s, Some(k)));
        }
    }
    let extra = n * 3 / 50;
    for _ in 0..extra {
        events.push((rng.next() * span_s + clock_s, None));
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    let ev: Vec<SyncEvent> = events
        .iter()
        .enumerate()
        .map(|(j, (t, who))| {
            if let Some(k) = who {
                truth_events.push((*k, j));
            }
            SyncEvent {
                id: format!("{j}"),
                t_s: *t,
            }
        })
        .collect();
    let truth: std::collections::BTreeMap<usize, usize> = truth_events.into_iter().collect();
    println!(
        "{n} images in {strips} strips, {} events ({} missed, {extra} extra), camera events {clock_s:+} s off, search ±120 s",
        ev.len(),
        n + extra - ev.len(),
    );
    let t0 = Instant::now();
    let track = Track::new(tt, pp, vv, 30.0);
    println!(
        "track of {} records: {:.3} s",
        track.span_s().map_or(0, |_| (span_s + 400.0) as usize * 10),
        t0.elapsed().as_secs_f64()
    );
    let opts = SyncOptions {
        placement: Placement::Known,
        windows: windows(120.0, false),
        radius_m: 30.0,
        sparse_track: false,
    };
    let hours = SyncOptions {
        windows: windows(120.0, true),
        ..opts.clone()
    };
    type Case<'a> = (&'a str, Vec<SyncImage>, &'a SyncOptions);
    let centres_only: Vec<SyncImage> = images
        .iter()
        .map(|i| SyncImage {
            time_s: None,
            ..i.clone()
        })
        .collect();
    let times_only: Vec<SyncImage> = images
        .iter()
        .map(|i| SyncImage {
            centre: None,
            ..i.clone()
        })
        .collect();
    let similar = SyncOptions {
        placement: Placement::Similarity,
        ..opts.clone()
    };
    let turned = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 0.7);
    let sfm: Vec<SyncImage> = images
        .iter()
        .map(|i| SyncImage {
            time_s: None,
            centre: i
                .centre
                .map(|c| turned * c * 0.01 + Vector3::new(5.0, -3.0, 1.0)),
            ..i.clone()
        })
        .collect();
    let cases: Vec<Case> = vec![
        ("centres, ±120 s", centres_only.clone(), &opts),
        ("centres, ±120 s and every hour ±14 h", centres_only, &hours),
        (
            "times (camera clock 1 h off), every hour ±14 h",
            times_only,
            &hours,
        ),
        ("times and centres, every hour ±14 h", images, &hours),
        (
            "centres in an unknown similarity frame, ±120 s",
            sfm,
            &similar,
        ),
    ];
    for (what, imgs, o) in cases {
        let t0 = Instant::now();
        let s = match synchronise(&imgs, &ev, &track, o) {
            Ok(s) => s,
            Err(e) => {
                println!("{what}: {:.3} s — failed: {e}", t0.elapsed().as_secs_f64());
                continue;
            }
        };
        let secs = t0.elapsed().as_secs_f64();
        let right = s
            .pairs
            .iter()
            .filter(|(i, j, _)| truth.get(i) == Some(j))
            .count();
        println!(
            "{what}: {secs:.3} s — {} pairs ({right} the truth's of {}), {} images unpaired, offset {:+.4} s, confidence {:.3}",
            s.pairs.len(),
            truth.len(),
            s.unpaired_images.len(),
            s.offset_s,
            s.confidence
        );
    }
    Ok(())
}
