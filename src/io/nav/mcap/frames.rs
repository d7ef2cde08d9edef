//! ROS coordinate frames from `tf2_msgs/TFMessage` (`/tf_static`, and the parts of `/tf`
//! that never change), and the rotations that carry a sensor's values into the body frame.
//!
//! A `geometry_msgs/TransformStamped` with `header.frame_id` = P and `child_frame_id` = C
//! gives the pose of C in P: a point with coordinates x_C in C has x_P = R x_C + t in P,
//! R = R_P_from_C from the unit quaternion (x, y, z, w), t the translation. The frames form a
//! tree (tf's rule: one parent per child); the rotation between any two frames is the
//! product along the tree path between them, [`FrameTree::rotation`]. Frame names are
//! compared without a leading `/` (ROS 1 spelling).
//!
//! Applied to a sensor in frame F whose values become those of the body frame B (both
//! FLU, as REP 103; ours are FRD through D = diag(1, −1, −1)): with R_F_from_B from the tree
//! and M = D R_F_from_B D,
//! - orientation: R_B^l' = R_F^l' M (the attitude of F turned into the attitude of B);
//! - angular rates and the linear velocity of a twist: ω_B = Mᵀ ω_F, v_B = Mᵀ v_F (the
//!   velocity of F's origin; the lever-arm term ω × r between the origins is left out).

use super::ros2msg::{parse_schema, Plan};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::collections::{BTreeMap, HashMap};

/// The schema name of transform messages.
pub const TF_SCHEMA: &str = "tf2_msgs/TFMessage";

/// One transform: R_parent_from_child and the child's origin in the parent.
#[derive(Clone, Debug, PartialEq)]
pub struct Transform {
    pub parent: String,
    pub child: String,
    pub rotation: UnitQuaternion<f64>,
    pub translation_m: Vector3<f64>,
}

/// A compiled decoder of `TFMessage` payloads.
pub struct TfDecoder(Plan);

const NUMERIC: [&str; 7] = [
    "transform.translation.x",
    "transform.translation.y",
    "transform.translation.z",
    "transform.rotation.x",
    "transform.rotation.y",
    "transform.rotation.z",
    "transform.rotation.w",
];
const STRINGS: [&str; 2] = ["header.frame_id", "child_frame_id"];

fn frame_name(s: &str) -> String {
    s.trim().trim_start_matches('/').to_string()
}

impl TfDecoder {
    /// From the schema text of a `tf2_msgs/msg/TFMessage` channel.
    pub fn compile(name: &str, text: &str) -> Result<TfDecoder, String> {
        let schema = parse_schema(name, text).map_err(|e| e.to_string())?;
        Plan::compile_elements(&schema, &NUMERIC, &STRINGS)
            .map(TfDecoder)
            .map_err(|e| format!("schema '{name}': {e}"))
    }

    /// The transforms of one message; a quaternion that is not a rotation is an error.
    pub fn decode(&self, payload: &[u8]) -> Result<Vec<Transform>, String> {
        let mut out = Vec::new();
        let mut bad = None;
        self.0
            .decode_elements(payload, |v, s| {
                let q = crate::frames::rotation::unit_quaternion(v[6], v[3], v[4], v[5]);
                let q = match q {
                    Ok((q, _)) if v[..3].iter().all(|x| x.is_finite()) => q,
                    Ok(_) => {
                        bad.get_or_insert_with(|| {
                            format!(
                                "transform {} → {}: the translation is not finite",
                                s[0], s[1]
                            )
                        });
                        return;
                    }
                    Err(e) => {
                        bad.get_or_insert_with(|| format!("transform {} → {}: {e}", s[0], s[1]));
                        return;
                    }
                };
                out.push(Transform {
                    parent: frame_name(&s[0]),
                    child: frame_name(&s[1]),
                    rotation: q,
                    translation_m: Vector3::new(v[0], v[1], v[2]),
                });
            })
            .map_err(|e| e.to_string())?;
        match bad {
            Some(b) => Err(b),
            None => Ok(out),
        }
    }
}

/// The static frame tree of a log.
#[derive(Clone, Debug, Default)]
pub struct FrameTree {
    /// child → its transform from the parent.
    edges: BTreeMap<String, Transform>,
    /// What went into it, for the notes.
    pub notes: Vec<String>,
}

impl FrameTree {
    /// From the transforms of `/tf_static` and of `/tf` (the latter kept only where a
    /// parent–child pair never changes over the log).
    pub fn new(statics: Vec<Transform>, dynamic: Vec<Transform>) -> FrameTree {
        let mut tree = FrameTree::default();
        for t in statics {
            tree.edges.insert(t.child.clone(), t);
        }
        let n_static = tree.edges.len();
        let mut by_pair: HashMap<(String, String), (Transform, bool)> = HashMap::new();
        for t in dynamic {
            let key = (t.parent.clone(), t.child.clone());
            match by_pair.get_mut(&key) {
                Some((first, constant)) => {
                    *constant &= first.rotation.angle_to(&t.rotation) < 1e-9
                        && (first.translation_m - t.translation_m).norm() < 1e-9;
                }
                None => {
                    by_pair.insert(key, (t, true));
                }
            }
        }
        let mut constant = 0;
        let mut moving = Vec::new();
        for ((p, c), (t, is_constant)) in by_pair {
            if is_constant && !tree.edges.contains_key(&c) {
                tree.edges.insert(c, t);
                constant += 1;
            } else if !is_constant {
                moving.push(format!("{p} → {c}"));
            }
        }
        moving.sort();
        if n_static + constant > 0 {
            tree.notes.push(format!(
                "frames: {n_static} static transforms (/tf_static), {constant} constant ones from /tf{}",
                if moving.is_empty() {
                    String::new()
                } else {
                    format!("; moving, not used: {}", moving.join(", "))
                }
            ));
        }
        tree
    }

    /// Number of transforms.
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// The path of frames from `a` up to the root.
    fn ancestors(&self, a: &str) -> Vec<String> {
        let mut out = vec![a.to_string()];
        let mut at = a.to_string();
        while let Some(t) = self.edges.get(&at) {
            if out.contains(&t.parent) {
                break; // a cycle in hostile data
            }
            out.push(t.parent.clone());
            at = t.parent.clone();
        }
        out
    }

    /// R_to_from (to ← from), None when the frames are not connected.
    pub fn rotation(&self, to: &str, from: &str) -> Option<UnitQuaternion<f64>> {
        self.isometry(to, from).map(|(r, _)| r)
    }

    /// (R_to_from, origin of `from` in `to`), None when the frames are not connected.
    pub fn isometry(&self, to: &str, from: &str) -> Option<(UnitQuaternion<f64>, Vector3<f64>)> {
        let (to, from) = (frame_name(to), frame_name(from));
        let up_from = self.ancestors(&from);
        let up_to = self.ancestors(&to);
        let common = up_from.iter().find(|f| up_to.contains(f))?.clone();
        // root_from_x: pose of x in the common ancestor.
        let pose_in_common = |chain: &[String]| {
            let mut r = UnitQuaternion::identity();
            let mut t = Vector3::zeros();
            for f in chain.iter().take_while(|f| **f != common) {
                let e = &self.edges[f];
                // x_parent = R_e x_f + t_e: compose on the left.
                t = e.rotation * t + e.translation_m;
                r = e.rotation * r;
            }
            (r, t)
        };
        let (r_cf, t_cf) = pose_in_common(&up_from);
        let (r_ct, t_ct) = pose_in_common(&up_to);
        // x_to = R_ct⁻¹ (x_common − t_ct), x_common = R_cf x_from + t_cf.
        let r = r_ct.inverse() * r_cf;
        let t = r_ct.inverse() * (t_cf - t_ct);
        Some((r, t))
    }

    /// Every frame named in the tree.
    pub fn frames(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .edges
            .values()
            .flat_map(|t| [t.parent.clone(), t.child.clone()])
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// Is `frame` in the tree?
    pub fn knows(&self, frame: &str) -> bool {
        let f = frame_name(frame);
        self.edges.contains_key(&f) || self.edges.values().any(|t| t.parent == f)
    }
}

/// M = D R_F_from_B D: the FRD form of the rotation from body B to sensor frame F.
pub fn frd_sensor_from_body(r_f_from_b: &UnitQuaternion<f64>) -> Matrix3<f64> {
    let d = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    d * r_f_from_b.to_rotation_matrix().into_inner() * d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(p: &str, c: &str, axis: Vector3<f64>, angle: f64, tr: [f64; 3]) -> Transform {
        Transform {
            parent: p.into(),
            child: c.into(),
            rotation: UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle),
            translation_m: Vector3::from(tr),
        }
    }

    #[test]
    fn chains_compose_through_the_common_ancestor() {
        let z = Vector3::z();
        let tree = FrameTree::new(
            vec![
                t(
                    "base_link",
                    "imu_link",
                    Vector3::x(),
                    std::f64::consts::FRAC_PI_2,
                    [0.1, 0.0, 0.2],
                ),
                t("base_link", "gps", z, 0.0, [0.0, 0.0, 1.0]),
            ],
            vec![],
        );
        // A point at the IMU's origin is at (0.1, 0, 0.2) in base_link and (0.1, 0, −0.8) in gps.
        let (r, tr) = tree.isometry("gps", "imu_link").unwrap();
        assert!((tr - Vector3::new(0.1, 0.0, -0.8)).norm() < 1e-12);
        // imu_link's y axis is base_link's z (90° about x).
        assert!((r * Vector3::y() - Vector3::z()).norm() < 1e-12);
        let (r2, t2) = tree.isometry("imu_link", "gps").unwrap();
        assert!((r2 * tr + t2).norm() < 1e-12, "inverse");
        assert!(tree.rotation("imu_link", "nowhere").is_none());
    }

    #[test]
    fn only_constant_dynamic_transforms_are_static() {
        let z = Vector3::z();
        let tree = FrameTree::new(
            vec![],
            vec![
                t("odom", "base_link", z, 0.1, [0.0; 3]),
                t("odom", "base_link", z, 0.2, [0.0; 3]),
                t("base_link", "laser", z, 0.0, [0.1, 0.0, 0.0]),
                t("base_link", "laser", z, 0.0, [0.1, 0.0, 0.0]),
            ],
        );
        assert_eq!(tree.len(), 1);
        assert!(tree.knows("laser") && !tree.knows("odom"));
        assert!(tree.notes[0].contains("moving, not used: odom → base_link"));
    }
}
