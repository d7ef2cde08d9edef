//! ROS 2 message schemas (`ros2msg` text) and a CDR decoder driven by them.
//!
//! **Schema text** (docs/FORMATS.md §5.1): the top-level `.msg` text, then each
//! dependency after a line of `=` and a line `MSG: pkg/Type`. A field line is
//! `type name [default]`; `type` is a primitive, `pkg/Type`, a bare `Type` of the same
//! package (`Header` is `std_msgs/Header`, ROS 1 `time`/`duration` are
//! `builtin_interfaces/Time`/`Duration`), with an optional `[N]` (fixed array), `[]` or
//! `[<=N]` (sequence) suffix; `string<=N` is a bounded string. Lines with `=` after the name
//! are constants and carry no data; `#` starts a comment. Names `pkg/msg/Type` and `pkg/Type`
//! are the same type.
//!
//! **CDR** (§5.1, XCDR1 as emitted by rmw_fastrtps/cyclonedds): a 4-byte encapsulation
//! header (`00 01` little-endian, `00 00` big-endian; `00 06`/`00 07` plain XCDR2, whose
//! largest alignment is 4), then the fields in order, each primitive aligned to its size
//! counted from byte 4; strings are a u32 length including the NUL, then the bytes; fixed
//! arrays have no length; sequences a u32 count; nested messages are inlined; a message
//! with no fields is one `uint8`.
//!
//! A [`Plan`] is compiled once per channel from the schema and the field paths the caller
//! wants (`header.stamp.sec`, `orientation.w`, `position_covariance[0]`); decoding then
//! walks the bytes once, storing the wanted values as f64 and skipping everything else
//! (fixed arrays of primitives in one step). A new message type is therefore a table
//! entry, not new code.

use std::collections::HashMap;

/// A CDR primitive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    Bool,
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
    Str,
}

impl Prim {
    fn from_name(name: &str) -> Option<Prim> {
        Some(match name {
            "bool" => Prim::Bool,
            "int8" => Prim::I8,
            "uint8" | "byte" | "char" => Prim::U8,
            "int16" => Prim::I16,
            "uint16" => Prim::U16,
            "int32" => Prim::I32,
            "uint32" => Prim::U32,
            "int64" => Prim::I64,
            "uint64" => Prim::U64,
            "float32" => Prim::F32,
            "float64" => Prim::F64,
            "string" => Prim::Str,
            _ => return None,
        })
    }

    /// Size in bytes (strings: their length prefix).
    fn size(self) -> usize {
        match self {
            Prim::Bool | Prim::I8 | Prim::U8 => 1,
            Prim::I16 | Prim::U16 => 2,
            Prim::I32 | Prim::U32 | Prim::F32 | Prim::Str => 4,
            Prim::I64 | Prim::U64 | Prim::F64 => 8,
        }
    }
}

/// Element type of a field.
#[derive(Clone, Debug, PartialEq)]
pub enum Elem {
    Prim(Prim),
    /// Index into [`MsgSchema::defs`].
    Msg(usize),
}

/// How many elements a field has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arity {
    One,
    Fixed(usize),
    /// Bounded or unbounded sequence: a u32 count first.
    Seq,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FieldDef {
    pub name: String,
    pub elem: Elem,
    pub arity: Arity,
}

#[derive(Clone, Debug, PartialEq)]
pub struct MsgDef {
    /// Normalized `pkg/Type`.
    pub name: String,
    pub fields: Vec<FieldDef>,
}

/// A parsed schema: `defs[0]` is the top-level message.
#[derive(Clone, Debug, PartialEq)]
pub struct MsgSchema {
    pub defs: Vec<MsgDef>,
}

/// Errors of schema parsing, plan compilation and decoding (the caller adds file and offset).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CdrError {
    #[error("schema '{schema}': {message}")]
    Schema { schema: String, message: String },
    #[error("message has no field '{0}' (or it is not a number)")]
    NoField(String),
    #[error("field '{field}': message ends at byte {len} of its payload, {need} more needed at byte {at}")]
    Truncated {
        field: String,
        at: usize,
        need: usize,
        len: usize,
    },
    #[error("encapsulation {0:#06x} is not plain CDR (XCDR1/XCDR2 plain); delimited or parameter-list CDR is not supported")]
    Encapsulation(u16),
    #[error("payload of {0} bytes is shorter than the 4-byte CDR encapsulation header")]
    NoHeader(usize),
}

/// `pkg/msg/Type` → `pkg/Type`.
pub fn normalize_type_name(name: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", ty] => format!("{pkg}/{ty}"),
        _ => name.to_string(),
    }
}

struct RawField {
    ty: String,
    arity: Arity,
    name: String,
}

fn schema_err(schema: &str, message: impl Into<String>) -> CdrError {
    CdrError::Schema {
        schema: schema.to_string(),
        message: message.into(),
    }
}

fn parse_field_line(schema: &str, line: &str) -> Result<Option<RawField>, CdrError> {
    let mut it = line.split_whitespace();
    let (Some(ty), Some(name)) = (it.next(), it.next()) else {
        return Err(schema_err(
            schema,
            format!("cannot read field line '{line}'"),
        ));
    };
    // Constants: `TYPE NAME=VALUE` or `TYPE NAME = VALUE`.
    if name.contains('=') || it.next().is_some_and(|t| t.starts_with('=')) {
        return Ok(None);
    }
    let (base, arity) = match ty.find('[') {
        Some(i) => {
            let spec = ty[i + 1..].trim_end_matches(']');
            let arity = if spec.is_empty() || spec.starts_with("<=") {
                Arity::Seq
            } else {
                Arity::Fixed(spec.parse().map_err(|_| {
                    schema_err(
                        schema,
                        format!("bad array size in '{ty}' of field '{name}'"),
                    )
                })?)
            };
            (&ty[..i], arity)
        }
        None => (ty, Arity::One),
    };
    // Bounded strings `string<=N`.
    let base = base.split("<=").next().unwrap_or(base);
    Ok(Some(RawField {
        ty: base.to_string(),
        arity,
        name: name.to_string(),
    }))
}

/// Parses `ros2msg` schema text for the message type `name`.
pub fn parse_schema(name: &str, text: &str) -> Result<MsgSchema, CdrError> {
    let root = normalize_type_name(name);
    let mut sections: Vec<(String, Vec<RawField>)> = vec![(root.clone(), Vec::new())];
    for raw_line in text.lines() {
        let line = raw_line.trim();
        if line.len() >= 3 && line.chars().all(|c| c == '=') {
            sections.push((String::new(), Vec::new()));
            continue;
        }
        let Some(last) = sections.last_mut() else {
            continue;
        };
        if let Some(dep) = line.strip_prefix("MSG:") {
            last.0 = normalize_type_name(dep.trim());
            continue;
        }
        let content = match line.find('#') {
            Some(i) => line[..i].trim(),
            None => line,
        };
        if content.is_empty() {
            continue;
        }
        if let Some(f) = parse_field_line(&root, content)? {
            last.1.push(f);
        }
    }
    let index: HashMap<String, usize> = sections
        .iter()
        .enumerate()
        .map(|(i, (n, _))| (n.clone(), i))
        .collect();
    let mut defs = Vec::with_capacity(sections.len());
    for (sname, raws) in &sections {
        if sname.is_empty() {
            return Err(schema_err(
                &root,
                "a dependency section lacks its 'MSG: pkg/Type' line",
            ));
        }
        let package = sname.split('/').next().unwrap_or("");
        let mut fields = Vec::with_capacity(raws.len());
        for r in raws {
            let elem = match Prim::from_name(&r.ty) {
                Some(p) => Elem::Prim(p),
                None => {
                    let full = match r.ty.as_str() {
                        "Header" => "std_msgs/Header".to_string(),
                        "time" => "builtin_interfaces/Time".to_string(),
                        "duration" => "builtin_interfaces/Duration".to_string(),
                        t if t.contains('/') => normalize_type_name(t),
                        t => format!("{package}/{t}"),
                    };
                    let i = index.get(&full).ok_or_else(|| {
                        schema_err(
                            &root,
                            format!(
                                "type '{}' of field '{}' in '{sname}' is not defined in the schema",
                                r.ty, r.name
                            ),
                        )
                    })?;
                    Elem::Msg(*i)
                }
            };
            fields.push(FieldDef {
                name: r.name.clone(),
                elem,
                arity: r.arity,
            });
        }
        if fields.is_empty() {
            // rosidl gives an empty message one uint8 member.
            fields.push(FieldDef {
                name: "structure_needs_at_least_one_member".into(),
                elem: Elem::Prim(Prim::U8),
                arity: Arity::One,
            });
        }
        defs.push(MsgDef {
            name: sname.clone(),
            fields,
        });
    }
    let schema = MsgSchema { defs };
    schema.check_acyclic(0, 0)?;
    Ok(schema)
}

impl MsgSchema {
    fn check_acyclic(&self, def: usize, depth: usize) -> Result<(), CdrError> {
        if depth > 32 {
            return Err(schema_err(
                &self.defs[0].name,
                "message types nest deeper than 32 levels (a cycle?)",
            ));
        }
        for f in &self.defs[def].fields {
            if let Elem::Msg(i) = f.elem {
                self.check_acyclic(i, depth + 1)?;
            }
        }
        Ok(())
    }

    /// The top-level message's name.
    pub fn name(&self) -> &str {
        &self.defs[0].name
    }

    /// Every scalar leaf path of the message (arrays and sequences of messages are not
    /// expanded; fixed arrays of primitives are listed element by element), at most
    /// 100 000 of them.
    pub fn leaf_paths(&self) -> Vec<String> {
        let mut out = Vec::new();
        self.collect_leaves(0, "", &mut out);
        out
    }

    fn collect_leaves(&self, def: usize, prefix: &str, out: &mut Vec<String>) {
        for f in &self.defs[def].fields {
            if out.len() >= MAX_FIELDS {
                return;
            }
            let path = if prefix.is_empty() {
                f.name.clone()
            } else {
                format!("{prefix}.{}", f.name)
            };
            match (&f.elem, f.arity) {
                (Elem::Prim(Prim::Str), _) | (_, Arity::Seq) => {}
                (Elem::Prim(_), Arity::One) => out.push(path),
                (Elem::Prim(_), Arity::Fixed(n)) => {
                    let n = n.min(MAX_FIELDS - out.len());
                    out.extend((0..n).map(|k| format!("{path}[{k}]")));
                }
                (Elem::Msg(i), Arity::One) => self.collect_leaves(*i, &path, out),
                (Elem::Msg(_), Arity::Fixed(_)) => {}
            }
        }
    }
}

#[derive(Clone, Debug)]
enum Op {
    /// One primitive; `slot` receives it as f64 (strings: the string slot).
    One {
        prim: Prim,
        slot: Option<usize>,
        field: usize,
    },
    /// A fixed array of primitives; `picks` are (element, slot).
    Fixed {
        prim: Prim,
        n: usize,
        picks: Vec<(usize, usize)>,
        field: usize,
    },
    /// A sequence of primitives, skipped.
    Seq { prim: Prim, field: usize },
    /// A fixed array of `n` strings, skipped (one op, however large `n`: the payload
    /// bounds the work).
    FixedStrings { n: usize, field: usize },
    /// A fixed array (`Some(n)`) or a sequence (`None`) of messages, skipped.
    Structs {
        n: Option<usize>,
        body: Vec<Op>,
        field: usize,
    },
}

/// A compiled decoder for one message type and a set of wanted paths.
#[derive(Clone, Debug)]
pub struct Plan {
    ops: Vec<Op>,
    /// Field paths, for error messages.
    fields: Vec<String>,
    /// Number of numeric slots (= wanted paths).
    pub slots: usize,
    /// Wanted paths that are strings, with their string slot.
    string_slots: usize,
}

/// A compiled plan never holds more fields than this (a hostile schema could nest types
/// so that inlining them grows exponentially).
const MAX_FIELDS: usize = 100_000;

/// Segments of a wanted path: `a.b[3]` → [("a", None), ("b", Some(3))].
fn split_path(path: &str) -> Vec<(&str, Option<usize>)> {
    path.split('.')
        .map(|seg| match seg.find('[') {
            Some(i) => (
                &seg[..i],
                seg[i + 1..].trim_end_matches(']').parse::<usize>().ok(),
            ),
            None => (seg, None),
        })
        .collect()
}

impl Plan {
    /// Compiles a plan storing `numeric[k]` into slot k and `strings[k]` into string slot k.
    pub fn compile(
        schema: &MsgSchema,
        numeric: &[&str],
        strings: &[&str],
    ) -> Result<Plan, CdrError> {
        let mut plan = Plan {
            ops: Vec::new(),
            fields: Vec::new(),
            slots: numeric.len(),
            string_slots: strings.len(),
        };
        let num: Vec<Vec<(&str, Option<usize>)>> = numeric.iter().map(|p| split_path(p)).collect();
        let strs: Vec<Vec<(&str, Option<usize>)>> = strings.iter().map(|p| split_path(p)).collect();
        let mut found_num = vec![false; numeric.len()];
        let mut found_str = vec![false; strings.len()];
        let mut ops = Vec::new();
        plan.compile_def(
            schema,
            0,
            "",
            0,
            &num,
            &strs,
            &mut found_num,
            &mut found_str,
            &mut ops,
        )?;
        plan.ops = ops;
        if let Some(k) = found_num.iter().position(|f| !f) {
            return Err(CdrError::NoField(numeric[k].to_string()));
        }
        if let Some(k) = found_str.iter().position(|f| !f) {
            return Err(CdrError::NoField(strings[k].to_string()));
        }
        Ok(plan)
    }

    #[allow(clippy::too_many_arguments)]
    fn compile_def(
        &mut self,
        schema: &MsgSchema,
        def: usize,
        prefix: &str,
        depth: usize,
        num: &[Vec<(&str, Option<usize>)>],
        strs: &[Vec<(&str, Option<usize>)>],
        found_num: &mut [bool],
        found_str: &mut [bool],
        ops: &mut Vec<Op>,
    ) -> Result<(), CdrError> {
        for f in &schema.defs[def].fields {
            if self.fields.len() > MAX_FIELDS {
                return Err(schema_err(
                    schema.name(),
                    format!("the message expands to more than {MAX_FIELDS} fields"),
                ));
            }
            let path = if prefix.is_empty() {
                f.name.clone()
            } else {
                format!("{prefix}.{}", f.name)
            };
            let field = self.fields.len();
            self.fields.push(path.clone());
            // Wanted paths that name this field at this depth.
            let hits =
                |wanted: &[Vec<(&str, Option<usize>)>]| -> Vec<(usize, Option<usize>, bool)> {
                    wanted
                        .iter()
                        .enumerate()
                        .filter(|(_, segs)| segs.len() > depth && segs[depth].0 == f.name)
                        .map(|(k, segs)| (k, segs[depth].1, segs.len() == depth + 1))
                        .collect()
                };
            let nh = hits(num);
            let sh = hits(strs);
            match (&f.elem, f.arity) {
                (Elem::Prim(p), Arity::One) => {
                    let slot = if *p == Prim::Str {
                        sh.iter().find(|h| h.2 && h.1.is_none()).map(|h| h.0)
                    } else {
                        nh.iter().find(|h| h.2 && h.1.is_none()).map(|h| h.0)
                    };
                    if let Some(k) = slot {
                        if *p == Prim::Str {
                            found_str[k] = true;
                        } else {
                            found_num[k] = true;
                        }
                    }
                    ops.push(Op::One {
                        prim: *p,
                        slot,
                        field,
                    });
                }
                (Elem::Prim(p), Arity::Fixed(n)) if *p != Prim::Str => {
                    let mut picks = Vec::new();
                    for (k, idx, leaf) in nh {
                        if let (true, Some(i)) = (leaf, idx) {
                            if i < n {
                                picks.push((i, k));
                                found_num[k] = true;
                            }
                        }
                    }
                    ops.push(Op::Fixed {
                        prim: *p,
                        n,
                        picks,
                        field,
                    });
                }
                (Elem::Prim(_), Arity::Fixed(n)) => ops.push(Op::FixedStrings { n, field }),
                (Elem::Prim(p), Arity::Seq) => ops.push(Op::Seq { prim: *p, field }),
                (Elem::Msg(i), Arity::One) => {
                    let sub_num: Vec<bool> = (0..num.len())
                        .map(|k| nh.iter().any(|h| h.0 == k))
                        .collect();
                    let sub_str: Vec<bool> = (0..strs.len())
                        .map(|k| sh.iter().any(|h| h.0 == k))
                        .collect();
                    // Only descend with the paths that go through this field.
                    let num_here: Vec<Vec<(&str, Option<usize>)>> = num
                        .iter()
                        .zip(&sub_num)
                        .map(|(s, &on)| if on { s.clone() } else { Vec::new() })
                        .collect();
                    let str_here: Vec<Vec<(&str, Option<usize>)>> = strs
                        .iter()
                        .zip(&sub_str)
                        .map(|(s, &on)| if on { s.clone() } else { Vec::new() })
                        .collect();
                    self.compile_def(
                        schema,
                        *i,
                        &path,
                        depth + 1,
                        &num_here,
                        &str_here,
                        found_num,
                        found_str,
                        ops,
                    )?;
                }
                (Elem::Msg(i), arity) => {
                    let mut body = Vec::new();
                    let none_num: Vec<Vec<(&str, Option<usize>)>> = vec![Vec::new(); num.len()];
                    let none_str: Vec<Vec<(&str, Option<usize>)>> = vec![Vec::new(); strs.len()];
                    let mut dn = vec![false; num.len()];
                    let mut ds = vec![false; strs.len()];
                    self.compile_def(
                        schema,
                        *i,
                        &path,
                        depth + 1,
                        &none_num,
                        &none_str,
                        &mut dn,
                        &mut ds,
                        &mut body,
                    )?;
                    let n = match arity {
                        Arity::Fixed(n) => Some(n),
                        _ => None,
                    };
                    ops.push(Op::Structs { n, body, field });
                }
            }
        }
        Ok(())
    }

    /// Decodes one CDR payload (with its encapsulation header). `out` gets one value per
    /// numeric slot — every slot is written, or the decode fails —, and `strings`, when
    /// given, the string slots.
    pub fn decode(
        &self,
        payload: &[u8],
        out: &mut [f64],
        mut strings: Option<&mut Vec<String>>,
    ) -> Result<(), CdrError> {
        let mut cur = Self::cursor(payload)?;
        if let Some(s) = strings.as_deref_mut() {
            s.clear();
            s.resize(self.string_slots, String::new());
        }
        self.run(&self.ops, &mut cur, out, &mut strings)
    }

    fn run(
        &self,
        ops: &[Op],
        cur: &mut Cursor,
        out: &mut [f64],
        strings: &mut Option<&mut Vec<String>>,
    ) -> Result<(), CdrError> {
        for op in ops {
            match op {
                Op::One { prim, slot, field } => {
                    if *prim == Prim::Str {
                        let s = cur.string().map_err(|e| self.truncated(*field, e))?;
                        if let (Some(k), Some(strs)) = (slot, strings.as_deref_mut()) {
                            strs[*k] = String::from_utf8_lossy(s).into_owned();
                        }
                    } else {
                        let v = cur.prim(*prim).map_err(|e| self.truncated(*field, e))?;
                        if let Some(k) = slot {
                            out[*k] = v;
                        }
                    }
                }
                Op::Fixed {
                    prim,
                    n,
                    picks,
                    field,
                } => {
                    let size = prim.size();
                    cur.align(size);
                    let start = cur.pos;
                    let bytes = size.saturating_mul(*n);
                    cur.need(bytes).map_err(|e| self.truncated(*field, e))?;
                    for &(i, k) in picks {
                        cur.pos = start + i * size;
                        out[k] = cur.prim(*prim).map_err(|e| self.truncated(*field, e))?;
                    }
                    cur.pos = start + bytes;
                }
                Op::Seq { prim, field } => {
                    let count =
                        cur.prim(Prim::U32).map_err(|e| self.truncated(*field, e))? as usize;
                    if *prim == Prim::Str {
                        for _ in 0..count {
                            cur.string().map_err(|e| self.truncated(*field, e))?;
                        }
                    } else {
                        let size = prim.size();
                        if count > 0 {
                            cur.align(size);
                        }
                        let bytes = size.saturating_mul(count);
                        cur.need(bytes).map_err(|e| self.truncated(*field, e))?;
                        cur.pos += bytes;
                    }
                }
                Op::FixedStrings { n, field } => {
                    // Each string takes at least its 4-byte length: a count beyond the
                    // payload fails at once.
                    if n.saturating_mul(4) > cur.buf.len() {
                        return Err(
                            self.truncated(*field, (cur.pos, n.saturating_mul(4), cur.buf.len()))
                        );
                    }
                    for _ in 0..*n {
                        cur.string().map_err(|e| self.truncated(*field, e))?;
                    }
                }
                Op::Structs { n, body, field } => {
                    let count = match n {
                        Some(n) => *n,
                        None => {
                            cur.prim(Prim::U32).map_err(|e| self.truncated(*field, e))? as usize
                        }
                    };
                    if count > cur.buf.len() {
                        return Err(self.truncated(*field, (cur.pos, count, cur.buf.len())));
                    }
                    for _ in 0..count {
                        self.run(body, cur, out, &mut None)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Compiles a plan for the elements of a message whose first field is a sequence of
    /// messages (`tf2_msgs/TFMessage`: `TransformStamped[] transforms`): the paths are those
    /// of one element; [`Plan::decode_elements`] decodes every element.
    pub fn compile_elements(
        schema: &MsgSchema,
        numeric: &[&str],
        strings: &[&str],
    ) -> Result<Plan, CdrError> {
        let elem = match schema.defs[0].fields.first() {
            Some(FieldDef {
                elem: Elem::Msg(i),
                arity: Arity::Seq,
                ..
            }) => *i,
            _ => {
                return Err(schema_err(
                    schema.name(),
                    "the first field is not a sequence of messages",
                ))
            }
        };
        let sub = MsgSchema {
            defs: {
                // The element type first, the others after it: indices stay valid by
                // swapping the element's definition with the top level's.
                let mut d = schema.defs.clone();
                d.swap(0, elem);
                for def in &mut d {
                    for f in &mut def.fields {
                        if let Elem::Msg(i) = &mut f.elem {
                            *i = if *i == 0 {
                                elem
                            } else if *i == elem {
                                0
                            } else {
                                *i
                            };
                        }
                    }
                }
                d
            },
        };
        Plan::compile(&sub, numeric, strings)
    }

    /// Decodes every element of the leading sequence of a payload (a plan from
    /// [`Plan::compile_elements`]): `each(values, strings)` per element.
    pub fn decode_elements(
        &self,
        payload: &[u8],
        mut each: impl FnMut(&[f64], &[String]),
    ) -> Result<(), CdrError> {
        let mut cur = Self::cursor(payload)?;
        let count = cur.prim(Prim::U32).map_err(|e| self.truncated(0, e))? as usize;
        // Each element takes at least a byte: a count beyond the payload fails at once.
        if count > cur.buf.len() {
            return Err(self.truncated(0, (cur.pos, count, cur.buf.len())));
        }
        let mut out = vec![f64::NAN; self.slots];
        let mut strings = vec![String::new(); self.string_slots];
        for _ in 0..count {
            self.run(&self.ops, &mut cur, &mut out, &mut Some(&mut strings))?;
            each(&out, &strings);
        }
        Ok(())
    }

    /// A cursor after the encapsulation header.
    fn cursor(payload: &[u8]) -> Result<Cursor<'_>, CdrError> {
        if payload.len() < 4 {
            return Err(CdrError::NoHeader(payload.len()));
        }
        let rep = u16::from_be_bytes([payload[0], payload[1]]);
        let (le, max_align) = match rep {
            0x0000 => (false, 8),
            0x0001 => (true, 8),
            0x0006 => (false, 4),
            0x0007 => (true, 4),
            other => return Err(CdrError::Encapsulation(other)),
        };
        Ok(Cursor {
            buf: &payload[4..],
            pos: 0,
            le,
            max_align,
        })
    }

    fn truncated(&self, field: usize, (at, need, len): Short) -> CdrError {
        CdrError::Truncated {
            field: self.fields.get(field).cloned().unwrap_or_default(),
            at,
            need,
            len,
        }
    }
}

/// A short read: (position, bytes missing, payload length).
type Short = (usize, usize, usize);

struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
    le: bool,
    max_align: usize,
}

impl<'a> Cursor<'a> {
    fn align(&mut self, size: usize) {
        let a = size.min(self.max_align);
        if a > 1 {
            self.pos = self.pos.div_ceil(a) * a;
        }
    }

    /// Checks `n` bytes are there at the current position: Err((at, missing)).
    fn need(&self, n: usize) -> Result<(), Short> {
        let end = self.pos.saturating_add(n);
        if end > self.buf.len() {
            Err((self.pos, end.saturating_sub(self.buf.len()), self.buf.len()))
        } else {
            Ok(())
        }
    }

    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], Short> {
        self.align(N);
        self.need(N)?;
        let mut b = [0u8; N];
        b.copy_from_slice(&self.buf[self.pos..self.pos + N]);
        self.pos += N;
        if !self.le {
            b.reverse();
        }
        Ok(b)
    }

    fn prim(&mut self, p: Prim) -> Result<f64, Short> {
        Ok(match p {
            Prim::Bool | Prim::U8 => self.bytes::<1>()?[0] as f64,
            Prim::I8 => self.bytes::<1>()?[0] as i8 as f64,
            Prim::I16 => i16::from_le_bytes(self.bytes()?) as f64,
            Prim::U16 => u16::from_le_bytes(self.bytes()?) as f64,
            Prim::I32 => i32::from_le_bytes(self.bytes()?) as f64,
            Prim::U32 | Prim::Str => u32::from_le_bytes(self.bytes()?) as f64,
            Prim::I64 => i64::from_le_bytes(self.bytes()?) as f64,
            Prim::U64 => u64::from_le_bytes(self.bytes()?) as f64,
            Prim::F32 => f32::from_le_bytes(self.bytes()?) as f64,
            Prim::F64 => f64::from_le_bytes(self.bytes()?),
        })
    }

    fn string(&mut self) -> Result<&'a [u8], Short> {
        let len = u32::from_le_bytes(self.bytes()?) as usize;
        self.need(len)?;
        let s = &self.buf[self.pos..self.pos + len];
        self.pos += len;
        Ok(s.strip_suffix(&[0]).unwrap_or(s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCHEMA: &str = "\
# a comment line
uint8 MODE_A=1   # a constant
string NAME = \"x=y\"
std_msgs/Header header
float64[3] vals   # fixed array
int32[] seq
string<=8 bounded
Inner[2] pair
Inner one
uint16 last 7
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: pkg/Inner
int8 a
float64 b
";

    /// Writes the payload by hand: `le` byte order, `max_align` (8 XCDR1, 4 XCDR2).
    fn payload(le: bool, max_align: usize) -> Vec<u8> {
        let mut b: Vec<u8> = vec![0, if le { 1 } else { 0 }, 0, 0];
        if max_align == 4 {
            b[1] += 6;
        }
        fn put(b: &mut Vec<u8>, bytes: &[u8], le: bool, max_align: usize) {
            let a = bytes.len().min(max_align);
            while (b.len() - 4) % a != 0 {
                b.push(0);
            }
            if le {
                b.extend_from_slice(bytes);
            } else {
                b.extend(bytes.iter().rev());
            }
        }
        let mut p = |bytes: &[u8]| put(&mut b, bytes, le, max_align);
        p(&7i32.to_le_bytes());
        p(&9u32.to_le_bytes());
        p(&4u32.to_le_bytes());
        // "gps\0" as raw bytes: one byte at a time (no alignment, no swapping).
        for c in b"gps\0" {
            p(&[*c]);
        }
        for v in [1.5f64, -2.5, 3.25] {
            p(&v.to_le_bytes());
        }
        p(&2u32.to_le_bytes());
        p(&(-5i32).to_le_bytes());
        p(&6i32.to_le_bytes());
        p(&3u32.to_le_bytes());
        for c in b"ab\0" {
            p(&[*c]);
        }
        for (a, bv) in [(1i8, 0.5f64), (2, 0.75), (3, 0.125)] {
            p(&a.to_le_bytes());
            p(&bv.to_le_bytes());
        }
        p(&513u16.to_le_bytes());
        b
    }

    #[test]
    fn schema_text_parses_constants_comments_arrays_and_dependencies() {
        let s = parse_schema("pkg/msg/Test", SCHEMA).unwrap();
        assert_eq!(s.name(), "pkg/Test");
        let names: Vec<&str> = s.defs[0].fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(
            names,
            ["header", "vals", "seq", "bounded", "pair", "one", "last"]
        );
        assert_eq!(s.defs[0].fields[1].arity, Arity::Fixed(3));
        assert_eq!(s.defs[0].fields[2].arity, Arity::Seq);
        assert_eq!(
            s.leaf_paths(),
            [
                "header.stamp.sec",
                "header.stamp.nanosec",
                "vals[0]",
                "vals[1]",
                "vals[2]",
                "one.a",
                "one.b",
                "last"
            ]
        );
        let bad = parse_schema("pkg/Bad", "Missing thing\n").unwrap_err();
        assert!(
            bad.to_string().contains("type 'Missing' of field 'thing'"),
            "{bad}"
        );
    }

    #[test]
    fn decodes_both_byte_orders_and_xcdr2_alignment() {
        let s = parse_schema("pkg/Test", SCHEMA).unwrap();
        let paths = [
            "header.stamp.sec",
            "header.stamp.nanosec",
            "vals[2]",
            "vals[0]",
            "one.a",
            "one.b",
            "last",
        ];
        let plan = Plan::compile(&s, &paths, &["header.frame_id", "bounded"]).unwrap();
        for (le, align) in [(true, 8), (false, 8), (true, 4), (false, 4)] {
            let mut out = vec![f64::NAN; paths.len()];
            let mut strs = Vec::new();
            plan.decode(&payload(le, align), &mut out, Some(&mut strs))
                .unwrap();
            assert_eq!(
                out,
                [7.0, 9.0, 3.25, 1.5, 3.0, 0.125, 513.0],
                "le {le} align {align}"
            );
            assert_eq!(strs, ["gps", "ab"]);
        }
    }

    #[test]
    fn hostile_schemas_are_refused_not_expanded() {
        // 25 levels of two fields of the next type: 2^25 leaves if inlined.
        let mut text = String::from("pkg/L1 a\npkg/L1 b\n");
        for k in 1..25 {
            text += &format!(
                "{SEP}\nMSG: pkg/L{k}\npkg/L{n} a\npkg/L{n} b\n",
                SEP = "=".repeat(80),
                n = k + 1
            );
        }
        text += &format!("{}\nMSG: pkg/L25\nuint8 x\n", "=".repeat(80));
        let s = parse_schema("pkg/Top", &text).unwrap();
        let e = Plan::compile(&s, &["a.a.a.x"], &[]).unwrap_err();
        assert!(e.to_string().contains("more than"), "{e}");
        // A cycle.
        let cyc = format!("pkg/A a\n{}\nMSG: pkg/A\npkg/A again\n", "=".repeat(80));
        assert!(parse_schema("pkg/Top", &cyc)
            .unwrap_err()
            .to_string()
            .contains("deeper than 32"));
    }

    #[test]
    fn huge_declared_arrays_cost_nothing_until_a_payload_is_there() {
        // 1e8 strings or doubles: one op each, refused at decode against the payload.
        let text = "string[100000000] names\nfloat64[100000000] big\nfloat64 x\n";
        let s = parse_schema("pkg/Huge", text).unwrap();
        let plan = Plan::compile(&s, &["x"], &[]).unwrap();
        assert!(plan.ops.len() <= 3, "{} ops", plan.ops.len());
        let mut out = [0.0];
        let e = plan
            .decode(&[0, 1, 0, 0, 1, 0, 0, 0, b'a', 0], &mut out, None)
            .unwrap_err();
        assert!(e.to_string().contains("names"), "{e}");
        assert!(s.leaf_paths().len() <= MAX_FIELDS);
    }

    #[test]
    fn short_payloads_and_unknown_paths_are_errors() {
        let s = parse_schema("pkg/Test", SCHEMA).unwrap();
        let plan = Plan::compile(&s, &["last"], &[]).unwrap();
        let full = payload(true, 8);
        let mut out = [0.0];
        for cut in [0, 3, 10, 40, full.len() - 1] {
            assert!(
                plan.decode(&full[..cut], &mut out, None).is_err(),
                "cut {cut}"
            );
        }
        let e = plan
            .decode(&full[..full.len() - 1], &mut out, None)
            .unwrap_err();
        assert!(e.to_string().contains("field 'last'"), "{e}");
        assert!(matches!(
            Plan::compile(&s, &["vals[3]"], &[]),
            Err(CdrError::NoField(_))
        ));
        assert!(matches!(
            Plan::compile(&s, &["header.nope"], &[]),
            Err(CdrError::NoField(_))
        ));
        assert!(matches!(
            plan.decode(&[0, 8, 0, 0, 1], &mut out, None),
            Err(CdrError::Encapsulation(8))
        ));
    }
}
