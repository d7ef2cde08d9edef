//! One decoder interface over the three message encodings: ROS 2 CDR (schema `ros2msg`),
//! protobuf (schema = FileDescriptorSet) and JSON (schema `jsonschema`). Each is compiled
//! once per channel for the wanted paths and then fills a slice of f64 per message
//! (NaN: absent).

use super::container::Schema;
use super::messages::Family;
use super::protobuf::{Descriptors, ProtoPlan};
use super::ros2msg::{normalize_type_name, parse_schema, Plan};

#[derive(Clone, Debug)]
enum Inner {
    Cdr(Plan),
    Proto(ProtoPlan),
    Json(Vec<String>, Vec<String>),
}

/// A compiled decoder.
#[derive(Clone, Debug)]
pub struct Decoder {
    inner: Inner,
    pub slots: usize,
}

/// The decoder family of a channel, from its schema and message encodings.
pub fn family_of(schema: &Schema, message_encoding: &str) -> Option<Family> {
    match (schema.encoding.as_str(), message_encoding) {
        ("ros2msg", "cdr") => Some(Family::Ros2),
        ("jsonschema", "json") | ("", "json") => Some(Family::Json),
        ("protobuf", "protobuf") => Some(Family::Protobuf),
        _ => None,
    }
}

/// The schema name as the message table spells it.
pub fn table_name(schema: &Schema, family: Family) -> String {
    match family {
        Family::Ros2 => normalize_type_name(&schema.name),
        _ => schema.name.clone(),
    }
}

impl Decoder {
    /// Compiles a decoder; the error says why the schema does not give these paths.
    pub fn compile(
        schema: &Schema,
        family: Family,
        numeric: &[&str],
        strings: &[&str],
    ) -> Result<Decoder, String> {
        let inner = match family {
            Family::Ros2 => {
                let text = std::str::from_utf8(&schema.data)
                    .map_err(|_| format!("schema '{}' is not UTF-8 text", schema.name))?;
                let s = parse_schema(&schema.name, text).map_err(|e| e.to_string())?;
                Inner::Cdr(
                    Plan::compile(&s, numeric, strings)
                        .map_err(|e| format!("schema '{}': {e}", schema.name))?,
                )
            }
            Family::Protobuf => {
                let d = Descriptors::parse(&schema.data)
                    .map_err(|e| format!("schema '{}': {e}", schema.name))?;
                Inner::Proto(
                    ProtoPlan::compile(&d, &schema.name, numeric).map_err(|e| e.to_string())?,
                )
            }
            Family::Json => Inner::Json(
                numeric.iter().map(|s| s.to_string()).collect(),
                strings.iter().map(|s| s.to_string()).collect(),
            ),
        };
        Ok(Decoder {
            inner,
            slots: numeric.len(),
        })
    }

    /// Decodes one payload into `out`; `strings` (when given) gets the string paths.
    pub fn decode(
        &self,
        data: &[u8],
        out: &mut [f64],
        strings: Option<&mut Vec<String>>,
    ) -> Result<(), String> {
        match &self.inner {
            Inner::Cdr(p) => p.decode(data, out, strings).map_err(|e| e.to_string()),
            Inner::Proto(p) => p.decode(data, out).map_err(|e| e.to_string()),
            Inner::Json(num, strs) => {
                let v: serde_json::Value =
                    serde_json::from_slice(data).map_err(|e| format!("not JSON: {e}"))?;
                for (slot, path) in out.iter_mut().zip(num) {
                    *slot = json_at(&v, path)
                        .and_then(|x| x.as_f64())
                        .unwrap_or(f64::NAN);
                }
                if let Some(s) = strings {
                    s.clear();
                    s.extend(strs.iter().map(|p| {
                        json_at(&v, p)
                            .and_then(|x| x.as_str())
                            .unwrap_or_default()
                            .to_string()
                    }));
                }
                Ok(())
            }
        }
    }
}

fn json_at<'a>(v: &'a serde_json::Value, path: &str) -> Option<&'a serde_json::Value> {
    let mut cur = v;
    for seg in path.split('.') {
        let (name, index) = match seg.find('[') {
            Some(i) => (
                &seg[..i],
                seg[i + 1..].trim_end_matches(']').parse::<usize>().ok(),
            ),
            None => (seg, None),
        };
        cur = cur.get(name)?;
        if let Some(i) = index {
            cur = cur.get(i)?;
        }
    }
    Some(cur)
}
