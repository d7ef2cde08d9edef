//! What binary receiver logs (UBX, SBP) share: the notes on their framing.

/// The warnings of a binary receiver log's framing: frames skipped for a bad `check`
/// (their byte offsets) and a log cut inside its last frame (`kind`: "a UBX", "an SBP").
pub fn framing_notes(
    kind: &str,
    check: &str,
    bad: &[usize],
    truncated_at: Option<usize>,
) -> Vec<String> {
    let name = kind.split_whitespace().last().unwrap_or(kind);
    let mut notes = Vec::new();
    if let Some(first) = bad.first() {
        notes.push(format!(
            "warning: {} {name} frames with a bad {check} skipped, the first at byte {first}",
            bad.len()
        ));
    }
    if let Some(at) = truncated_at {
        notes.push(format!(
            "warning: the log ends inside {kind} frame at byte {at} (cut off while written); the frames before it are read"
        ));
    }
    notes
}
