//! Protobuf messages decoded from the schema's embedded `FileDescriptorSet`.
//!
//! MCAP's `protobuf` schema encoding stores a serialized `google.protobuf.FileDescriptorSet`
//! as the schema data and the message's full name as the schema name. The descriptor is
//! itself protobuf: `FileDescriptorSet.file = 1` (FileDescriptorProto: `package = 2`,
//! `message_type = 4`), `DescriptorProto` (`name = 1`, `field = 2`, `nested_type = 3`),
//! `FieldDescriptorProto` (`name = 1`, `number = 3`, `label = 4`, `type = 5`,
//! `type_name = 6`). We read exactly these fields with a small wire-format reader
//! (varint, 64-bit, length-delimited, 32-bit; groups are refused).
//!
//! Decoding follows the wanted field paths through the message: scalars of every protobuf
//! type, packed or unpacked repeated scalars by index (`position_covariance[0]`), nested
//! messages. Proto3 semantics: a singular scalar that is absent is 0 — but only inside a
//! message that is present, so an absent sub-message (`velocity`) leaves its values NaN.

use std::collections::HashMap;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProtoError {
    #[error("protobuf wire data ends inside a field at byte {0}")]
    Truncated(usize),
    #[error("protobuf wire type {0} at byte {1} is not supported")]
    WireType(u8, usize),
    #[error("descriptor set nests messages deeper than 64 levels")]
    TooDeep,
    #[error("descriptor set has no message '{0}'")]
    NoMessage(String),
    #[error("message '{message}' has no field '{field}'")]
    NoField { message: String, field: String },
}

#[derive(Clone, Debug)]
struct FieldDesc {
    name: String,
    number: u32,
    repeated: bool,
    ty: u32,
    type_name: String,
}

/// Message descriptors by full name (without the leading dot).
#[derive(Clone, Debug, Default)]
pub struct Descriptors {
    messages: HashMap<String, Vec<FieldDesc>>,
}

struct Wire<'a> {
    buf: &'a [u8],
    pos: usize,
}

enum Value<'a> {
    Varint(u64),
    Fixed64(u64),
    Bytes(&'a [u8]),
    Fixed32(u32),
}

impl<'a> Wire<'a> {
    fn new(buf: &'a [u8]) -> Self {
        Wire { buf, pos: 0 }
    }

    fn varint(&mut self) -> Result<u64, ProtoError> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = *self
                .buf
                .get(self.pos)
                .ok_or(ProtoError::Truncated(self.pos))?;
            self.pos += 1;
            v |= ((b & 0x7f) as u64) << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(ProtoError::Truncated(self.pos))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], ProtoError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        let end = end.ok_or(ProtoError::Truncated(self.pos))?;
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    /// The next (field number, value), or None at the end.
    fn next_field(&mut self) -> Result<Option<(u32, Value<'a>)>, ProtoError> {
        if self.pos >= self.buf.len() {
            return Ok(None);
        }
        let at = self.pos;
        let key = self.varint()?;
        let number = (key >> 3) as u32;
        let value = match (key & 7) as u8 {
            0 => Value::Varint(self.varint()?),
            1 => Value::Fixed64(u64::from_le_bytes(
                self.take(8)?
                    .try_into()
                    .map_err(|_| ProtoError::Truncated(at))?,
            )),
            2 => {
                let n = self.varint()? as usize;
                Value::Bytes(self.take(n)?)
            }
            5 => Value::Fixed32(u32::from_le_bytes(
                self.take(4)?
                    .try_into()
                    .map_err(|_| ProtoError::Truncated(at))?,
            )),
            w => return Err(ProtoError::WireType(w, at)),
        };
        Ok(Some((number, value)))
    }
}

fn string_of(v: &Value) -> String {
    match v {
        Value::Bytes(b) => String::from_utf8_lossy(b).into_owned(),
        _ => String::new(),
    }
}

fn varint_of(v: &Value) -> u64 {
    match v {
        Value::Varint(x) => *x,
        _ => 0,
    }
}

impl Descriptors {
    /// Parses a serialized `FileDescriptorSet`.
    pub fn parse(set: &[u8]) -> Result<Descriptors, ProtoError> {
        let mut d = Descriptors::default();
        let mut w = Wire::new(set);
        while let Some((n, v)) = w.next_field()? {
            if let (1, Value::Bytes(file)) = (n, v) {
                d.parse_file(file)?;
            }
        }
        Ok(d)
    }

    fn parse_file(&mut self, file: &[u8]) -> Result<(), ProtoError> {
        let mut package = String::new();
        let mut messages = Vec::new();
        let mut w = Wire::new(file);
        while let Some((n, v)) = w.next_field()? {
            match (n, v) {
                (2, v) => package = string_of(&v),
                (4, Value::Bytes(m)) => messages.push(m),
                _ => {}
            }
        }
        for m in messages {
            self.parse_message(&package, m, 0)?;
        }
        Ok(())
    }

    fn parse_message(&mut self, scope: &str, msg: &[u8], depth: usize) -> Result<(), ProtoError> {
        if depth > 64 {
            return Err(ProtoError::TooDeep);
        }
        let mut name = String::new();
        let mut fields = Vec::new();
        let mut nested = Vec::new();
        let mut w = Wire::new(msg);
        while let Some((n, v)) = w.next_field()? {
            match (n, v) {
                (1, v) => name = string_of(&v),
                (2, Value::Bytes(f)) => fields.push(parse_field(f)?),
                (3, Value::Bytes(m)) => nested.push(m),
                _ => {}
            }
        }
        let full = if scope.is_empty() {
            name
        } else {
            format!("{scope}.{name}")
        };
        for m in nested {
            self.parse_message(&full, m, depth + 1)?;
        }
        self.messages.insert(full, fields);
        Ok(())
    }

    pub fn has_message(&self, name: &str) -> bool {
        self.messages.contains_key(name)
    }
}

fn parse_field(f: &[u8]) -> Result<FieldDesc, ProtoError> {
    let mut fd = FieldDesc {
        name: String::new(),
        number: 0,
        repeated: false,
        ty: 0,
        type_name: String::new(),
    };
    let mut w = Wire::new(f);
    while let Some((n, v)) = w.next_field()? {
        match n {
            1 => fd.name = string_of(&v),
            3 => fd.number = varint_of(&v) as u32,
            4 => fd.repeated = varint_of(&v) == 3,
            5 => fd.ty = varint_of(&v) as u32,
            6 => fd.type_name = string_of(&v).trim_start_matches('.').to_string(),
            _ => {}
        }
    }
    Ok(fd)
}

const TYPE_MESSAGE: u32 = 11;

/// One node of the compiled path tree: a message and what is wanted from it.
#[derive(Clone, Debug, Default)]
struct Node {
    /// field number → wanted things.
    fields: HashMap<u32, Want>,
    /// Slots of singular scalars of this message (proto3 default 0 when the message is present).
    defaults: Vec<usize>,
}

#[derive(Clone, Debug)]
enum Want {
    /// A scalar of type `ty`: `slots` are (element index, slot); index None = singular.
    Scalar {
        ty: u32,
        slots: Vec<(Option<usize>, usize)>,
    },
    Message(Box<Node>),
}

/// A compiled protobuf decoder for one message type and a set of wanted paths.
#[derive(Clone, Debug)]
pub struct ProtoPlan {
    root: Node,
    pub slots: usize,
}

impl ProtoPlan {
    pub fn compile(
        desc: &Descriptors,
        message: &str,
        paths: &[&str],
    ) -> Result<ProtoPlan, ProtoError> {
        if !desc.has_message(message) {
            return Err(ProtoError::NoMessage(message.to_string()));
        }
        let mut root = Node::default();
        for (slot, path) in paths.iter().enumerate() {
            let mut node = &mut root;
            let mut msg = message.to_string();
            let segs: Vec<&str> = path.split('.').collect();
            for (d, seg) in segs.iter().enumerate() {
                let (name, index) = match seg.find('[') {
                    Some(i) => (
                        &seg[..i],
                        seg[i + 1..].trim_end_matches(']').parse::<usize>().ok(),
                    ),
                    None => (*seg, None),
                };
                let no_field = || ProtoError::NoField {
                    message: msg.clone(),
                    field: path.to_string(),
                };
                let fd = desc
                    .messages
                    .get(&msg)
                    .and_then(|fs| fs.iter().find(|f| f.name == name))
                    .ok_or_else(no_field)?
                    .clone();
                let last = d + 1 == segs.len();
                if last {
                    if fd.ty == TYPE_MESSAGE || fd.repeated != index.is_some() {
                        return Err(no_field());
                    }
                    if !fd.repeated {
                        node.defaults.push(slot);
                    }
                    let want = node.fields.entry(fd.number).or_insert(Want::Scalar {
                        ty: fd.ty,
                        slots: Vec::new(),
                    });
                    match want {
                        Want::Scalar { slots, .. } => slots.push((index, slot)),
                        Want::Message(_) => return Err(no_field()),
                    }
                } else {
                    if fd.ty != TYPE_MESSAGE || fd.repeated {
                        return Err(no_field());
                    }
                    let want = node
                        .fields
                        .entry(fd.number)
                        .or_insert_with(|| Want::Message(Box::default()));
                    node = match want {
                        Want::Message(n) => n,
                        Want::Scalar { .. } => return Err(no_field()),
                    };
                    msg = fd.type_name.clone();
                }
            }
        }
        Ok(ProtoPlan {
            root,
            slots: paths.len(),
        })
    }

    /// Decodes one message; `out` is set to NaN first.
    pub fn decode(&self, data: &[u8], out: &mut [f64]) -> Result<(), ProtoError> {
        out.iter_mut().for_each(|v| *v = f64::NAN);
        decode_node(&self.root, data, out)
    }
}

fn decode_node(node: &Node, data: &[u8], out: &mut [f64]) -> Result<(), ProtoError> {
    for &s in &node.defaults {
        out[s] = 0.0;
    }
    let mut counts: HashMap<u32, usize> = HashMap::new();
    let mut w = Wire::new(data);
    while let Some((n, v)) = w.next_field()? {
        let Some(want) = node.fields.get(&n) else {
            continue;
        };
        match want {
            Want::Message(sub) => {
                if let Value::Bytes(b) = v {
                    decode_node(sub, b, out)?;
                }
            }
            Want::Scalar { ty, slots } => {
                let count = counts.entry(n).or_insert(0);
                match (v, packable(*ty)) {
                    (Value::Bytes(b), Some(width)) => {
                        // Packed repeated scalars.
                        let mut pw = Wire::new(b);
                        while pw.pos < b.len() {
                            let x = match width {
                                0 => Value::Varint(pw.varint()?),
                                8 => Value::Fixed64(u64::from_le_bytes(
                                    pw.take(8)?
                                        .try_into()
                                        .map_err(|_| ProtoError::Truncated(pw.pos))?,
                                )),
                                _ => Value::Fixed32(u32::from_le_bytes(
                                    pw.take(4)?
                                        .try_into()
                                        .map_err(|_| ProtoError::Truncated(pw.pos))?,
                                )),
                            };
                            store(*ty, &x, *count, slots, out);
                            *count += 1;
                        }
                    }
                    (x, _) => {
                        store(*ty, &x, *count, slots, out);
                        *count += 1;
                    }
                }
            }
        }
    }
    Ok(())
}

/// Wire width of a packable scalar type: 0 varint, 8 or 4 bytes; None for strings/bytes/messages.
fn packable(ty: u32) -> Option<usize> {
    match ty {
        1 | 6 | 16 => Some(8),
        2 | 7 | 15 => Some(4),
        3 | 4 | 5 | 8 | 13 | 14 | 17 | 18 => Some(0),
        _ => None,
    }
}

fn store(ty: u32, v: &Value, element: usize, slots: &[(Option<usize>, usize)], out: &mut [f64]) {
    let x = match (ty, v) {
        (1, Value::Fixed64(b)) => f64::from_bits(*b),
        (2, Value::Fixed32(b)) => f32::from_bits(*b) as f64,
        (6, Value::Fixed64(b)) => *b as f64,
        (16, Value::Fixed64(b)) => *b as i64 as f64,
        (7, Value::Fixed32(b)) => *b as f64,
        (15, Value::Fixed32(b)) => *b as i32 as f64,
        (3, Value::Varint(b)) => *b as i64 as f64,
        (5 | 14, Value::Varint(b)) => *b as i64 as i32 as f64,
        (4 | 8 | 13, Value::Varint(b)) => *b as f64,
        (17, Value::Varint(b)) => (((*b >> 1) as i64) ^ -((*b & 1) as i64)) as i32 as f64,
        (18, Value::Varint(b)) => (((*b >> 1) as i64) ^ -((*b & 1) as i64)) as f64,
        _ => return,
    };
    for &(index, slot) in slots {
        match index {
            None => out[slot] = x,
            Some(i) if i == element => out[slot] = x,
            _ => {}
        }
    }
}
