//! The exposure events as a logger records them: each image's recorded epoch on the events'
//! clock (GPS time + `clock_offset_s`), less the `missed_triggers` images whose trigger was
//! lost, plus `extra_events` events with no image (each between two exposures, 30–70 % of
//! the way). Where triggers are missed or events added, the events are numbered as a
//! logger numbers them (1, 2, … in time order), so that only a pairing finds their images;
//! otherwise each event is named by its image, as a camera's own tags are.

use super::mission::Mission;
use super::rng::Rng;
use crate::frames::GpsTime;

/// One logged event: its id, its tag, and the image it belongs to (None: an extra event).
#[derive(Clone, Debug, PartialEq)]
pub struct LoggedEvent {
    pub id: String,
    pub t: GpsTime,
    pub image: Option<usize>,
}

/// Whether the events are a logger's numbered record rather than the images' own tags.
pub fn numbered(m: &Mission) -> bool {
    m.config.missed_triggers > 0 || m.config.extra_events > 0
}

/// The logged events (see the module docs), in time order.
pub fn logged_events(m: &Mission) -> Vec<LoggedEvent> {
    let cfg = &m.config;
    let n = m.images.len();
    let mut rng = Rng::stream(cfg.seed, "events");
    let mut missed = std::collections::BTreeSet::new();
    while missed.len() < cfg.missed_triggers.min(n.saturating_sub(2)) {
        missed.insert(1 + (rng.uniform() * (n - 2) as f64) as usize);
    }
    let mut events: Vec<LoggedEvent> = m
        .images
        .iter()
        .enumerate()
        .filter(|(k, _)| !missed.contains(k))
        .map(|(k, im)| LoggedEvent {
            id: im.image_id.clone(),
            t: im.t_recorded.saturating_plus_seconds(cfg.clock_offset_s),
            image: Some(k),
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&k| m.images[k].t_recorded);
    for e in 0..cfg.extra_events {
        let k = (rng.uniform() * (n - 1) as f64) as usize;
        let (a, b) = (
            m.images[order[k]].t_recorded,
            m.images[order[k + 1]].t_recorded,
        );
        let u = 0.3 + 0.4 * rng.uniform();
        events.push(LoggedEvent {
            id: format!("extra{}", e + 1),
            t: a.saturating_plus_seconds(u * b.seconds_since(a) + cfg.clock_offset_s),
            image: None,
        });
    }
    events.sort_by_key(|e| e.t);
    if numbered(m) {
        for (k, e) in events.iter_mut().enumerate() {
            e.id = (k + 1).to_string();
        }
    }
    events
}
