//! Protobuf wire bytes straight to JSON, for the message types whose JSON
//! needs nothing but their fields: proto3 scalars, enums, strings, bytes,
//! repeated fields, nested messages and `google.protobuf.Timestamp`. It
//! exists for speed. prost-reflect, the reference (and the fallback), first
//! builds a `DynamicMessage` that holds every element of a packed float
//! array as its own `Value` enum in a freshly grown `Vec`, then walks it
//! to serialise: on the bundled run-up that took twice the time of this
//! path (`cargo bench --bench replay`). Here each element is decoded by prost's own wire functions
//! (`prost::encoding::<kind>::merge`, what prost's generated code calls) and
//! written at once by serde_json's own formatter (`CompactFormatter`), into
//! the caller's buffer, without allocating.
//!
//! The output is prost-reflect's byte for byte: fields in number order,
//! every field without presence written even at its default, a nested
//! message only when present, non-finite floats as `"NaN"`/`"Infinity"`,
//! bytes as padded base64, unknown enum numbers as numbers. Anything off
//! the canonical encoding (an unknown or repeated singular field, fields
//! out of number order, a wire type that does not fit, bad UTF-8, a
//! timestamp out of range, any decode error) is handed back as
//! [`Fallback`], and the caller writes that message with prost-reflect,
//! which either gives the same bytes or names the problem. A schema with
//! oneofs, proto3 `optional`, maps, groups, proto2 or other well-known types
//! is not taken on at all ([`Transcoder::new`] returns None).

use std::collections::HashMap;
use std::io::Write as _;

use base64::display::Base64Display;
use base64::engine::general_purpose::STANDARD as BASE64_STANDARD;
use prost::Message as _;
use prost::encoding::{self, DecodeContext, WireType};
use prost_reflect::{Kind, MessageDescriptor, Syntax};
use serde_json::ser::{CompactFormatter, Formatter as _};

/// The message was not written: write it with prost-reflect instead.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fallback;

impl From<prost::DecodeError> for Fallback {
    fn from(_: prost::DecodeError) -> Self {
        Fallback
    }
}

/// Nesting deeper than prost's own recursion limit is left to prost-reflect,
/// which refuses it with prost's error.
const DEPTH_LIMIT: u32 = 100;

/// Seconds of the first and last instants RFC 3339 can write (years 1 and
/// 9999), the range prost-reflect accepts for a Timestamp.
const TIMESTAMP_SECONDS: std::ops::RangeInclusive<i64> = -62_135_596_800..=253_402_300_799;

/// Numeric and string kinds, each decoded by prost's function of that name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    Double,
    Float,
    Int32,
    Int64,
    Uint32,
    Uint64,
    Sint32,
    Sint64,
    Fixed32,
    Fixed64,
    Sfixed32,
    Sfixed64,
    Bool,
    String,
    Bytes,
}

/// What one field (or one element of a repeated field) holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    Scalar(Scalar),
    /// Index into [`Transcoder::enums`].
    Enum(usize),
    /// Index into [`Transcoder::types`].
    Message(usize),
    Timestamp,
}

impl Shape {
    /// Whether a repeated field of this shape may come packed.
    fn packable(self) -> bool {
        !matches!(
            self,
            Shape::Scalar(Scalar::String | Scalar::Bytes) | Shape::Message(_) | Shape::Timestamp
        )
    }
}

#[derive(Debug, Clone)]
struct Field {
    number: u32,
    /// `"name":`, escaped.
    key: Box<[u8]>,
    shape: Shape,
    repeated: bool,
}

#[derive(Debug, Clone)]
struct Type {
    /// In field number order.
    fields: Vec<Field>,
}

#[derive(Debug, Clone)]
struct Enum {
    /// `google.protobuf.NullValue` is written as `null`.
    null: bool,
    /// Number and quoted name, by number, as prost-reflect looks names up.
    names: Vec<(i32, Box<[u8]>)>,
    /// The number of an absent field.
    default: i32,
}

/// Writes the JSON of one message type and the types it contains.
#[derive(Debug, Clone)]
pub struct Transcoder {
    /// `types[0]` is the root.
    types: Vec<Type>,
    enums: Vec<Enum>,
}

impl Transcoder {
    /// A transcoder for `desc`, or None if it or a type it holds needs more
    /// than this module writes (see the module documentation).
    pub fn new(desc: &MessageDescriptor) -> Option<Transcoder> {
        if desc.full_name().starts_with("google.protobuf.") {
            return None;
        }
        let mut t = Transcoder {
            types: Vec::new(),
            enums: Vec::new(),
        };
        let mut seen = HashMap::new();
        t.add_type(desc, &mut seen)?;
        Some(t)
    }

    fn add_type(
        &mut self,
        desc: &MessageDescriptor,
        seen: &mut HashMap<String, usize>,
    ) -> Option<usize> {
        if let Some(&i) = seen.get(desc.full_name()) {
            return Some(i);
        }
        if desc.parent_file().syntax() != Syntax::Proto3
            || desc.is_map_entry()
            || desc.oneofs().len() > 0
        {
            return None;
        }
        let index = self.types.len();
        seen.insert(desc.full_name().to_string(), index);
        self.types.push(Type { fields: Vec::new() });
        let mut fields = Vec::with_capacity(desc.fields().len());
        // `fields()` iterates in field number order, as prost-reflect writes.
        for f in desc.fields() {
            if f.is_map() || f.is_group() || f.containing_oneof().is_some() {
                return None;
            }
            let shape = match f.kind() {
                Kind::Double => Shape::Scalar(Scalar::Double),
                Kind::Float => Shape::Scalar(Scalar::Float),
                Kind::Int32 => Shape::Scalar(Scalar::Int32),
                Kind::Int64 => Shape::Scalar(Scalar::Int64),
                Kind::Uint32 => Shape::Scalar(Scalar::Uint32),
                Kind::Uint64 => Shape::Scalar(Scalar::Uint64),
                Kind::Sint32 => Shape::Scalar(Scalar::Sint32),
                Kind::Sint64 => Shape::Scalar(Scalar::Sint64),
                Kind::Fixed32 => Shape::Scalar(Scalar::Fixed32),
                Kind::Fixed64 => Shape::Scalar(Scalar::Fixed64),
                Kind::Sfixed32 => Shape::Scalar(Scalar::Sfixed32),
                Kind::Sfixed64 => Shape::Scalar(Scalar::Sfixed64),
                Kind::Bool => Shape::Scalar(Scalar::Bool),
                Kind::String => Shape::Scalar(Scalar::String),
                Kind::Bytes => Shape::Scalar(Scalar::Bytes),
                Kind::Enum(e) => {
                    let default = e.default_value().number();
                    let mut numbers: Vec<i32> = e.values().map(|v| v.number()).collect();
                    numbers.sort_unstable();
                    numbers.dedup();
                    let names = numbers
                        .into_iter()
                        .map(|n| {
                            let name = e.get_value(n).expect("a number of the enum");
                            let quoted = serde_json::to_vec(name.name()).expect("a string");
                            (n, quoted.into_boxed_slice())
                        })
                        .collect();
                    self.enums.push(Enum {
                        null: e.full_name() == "google.protobuf.NullValue",
                        names,
                        default,
                    });
                    Shape::Enum(self.enums.len() - 1)
                }
                Kind::Message(m) if m.full_name() == "google.protobuf.Timestamp" => {
                    if !is_plain_timestamp(&m) {
                        return None;
                    }
                    Shape::Timestamp
                }
                Kind::Message(m) => {
                    if m.full_name().starts_with("google.protobuf.") {
                        return None;
                    }
                    Shape::Message(self.add_type(&m, seen)?)
                }
            };
            // Presence (proto3 `optional`) would mean writing a scalar only
            // when set; message fields have it and are handled.
            if f.supports_presence() && !matches!(shape, Shape::Message(_) | Shape::Timestamp) {
                return None;
            }
            let mut key = serde_json::to_vec(f.name()).expect("a string");
            key.push(b':');
            fields.push(Field {
                number: f.number(),
                key: key.into_boxed_slice(),
                shape,
                repeated: f.is_list(),
            });
        }
        self.types[index].fields = fields;
        Some(index)
    }

    /// Appends the JSON of one root message, or leaves `out` as it was and
    /// returns [`Fallback`].
    pub fn write(&self, data: &[u8], out: &mut Vec<u8>) -> Result<(), Fallback> {
        let mark = out.len();
        let written = self.message(0, data, out, 0);
        if written.is_err() {
            out.truncate(mark);
        }
        written
    }

    fn message(
        &self,
        t: usize,
        mut buf: &[u8],
        out: &mut Vec<u8>,
        depth: u32,
    ) -> Result<(), Fallback> {
        if depth >= DEPTH_LIMIT {
            return Err(Fallback);
        }
        let fields = &self.types[t].fields;
        out.push(b'{');
        let mut first = true;
        // Fields before `next` are written; with `open`, fields[next - 1] is
        // a list still taking elements (`items` so far).
        let mut next = 0;
        let mut open = false;
        let mut items = 0usize;
        while !buf.is_empty() {
            let (number, wire) = encoding::decode_key(&mut buf)?;
            if open && fields[next - 1].number == number {
                self.elements(&fields[next - 1], wire, &mut buf, out, &mut items, depth)?;
                continue;
            }
            if open {
                out.push(b']');
                open = false;
            }
            let Some(skip) = fields[next..].iter().position(|f| f.number == number) else {
                return Err(Fallback);
            };
            for f in &fields[next..next + skip] {
                self.absent(f, out, &mut first);
            }
            let f = &fields[next + skip];
            next += skip + 1;
            key(f, out, &mut first);
            if f.repeated {
                out.push(b'[');
                items = 0;
                open = true;
                self.elements(f, wire, &mut buf, out, &mut items, depth)?;
            } else {
                self.value(f.shape, wire, &mut buf, out, depth)?;
            }
        }
        if open {
            out.push(b']');
        }
        for f in &fields[next..] {
            self.absent(f, out, &mut first);
        }
        out.push(b'}');
        Ok(())
    }

    /// A field not in the wire bytes: its default, or nothing for a message.
    fn absent(&self, f: &Field, out: &mut Vec<u8>, first: &mut bool) {
        if f.repeated {
            key(f, out, first);
            out.extend_from_slice(b"[]");
            return;
        }
        let mut fmt = CompactFormatter;
        // Writing into a Vec cannot fail.
        let _ = match f.shape {
            Shape::Message(_) | Shape::Timestamp => return,
            Shape::Scalar(s) => {
                key(f, out, first);
                match s {
                    Scalar::Double => fmt.write_f64(out, 0.0),
                    Scalar::Float => fmt.write_f32(out, 0.0),
                    Scalar::Bool => fmt.write_bool(out, false),
                    Scalar::String | Scalar::Bytes => {
                        out.extend_from_slice(b"\"\"");
                        Ok(())
                    }
                    _ => fmt.write_u32(out, 0),
                }
            }
            Shape::Enum(e) => {
                key(f, out, first);
                let e = &self.enums[e];
                self.enum_value(e, e.default, out);
                Ok(())
            }
        };
    }

    /// Elements of a repeated field from one wire record: a packed run or
    /// one element.
    fn elements(
        &self,
        f: &Field,
        wire: WireType,
        buf: &mut &[u8],
        out: &mut Vec<u8>,
        items: &mut usize,
        depth: u32,
    ) -> Result<(), Fallback> {
        if wire == WireType::LengthDelimited && f.shape.packable() {
            let mut run = delimited(buf)?;
            let Shape::Scalar(s) = f.shape else {
                // Enums are varints.
                while !run.is_empty() {
                    comma(out, items);
                    self.value(f.shape, WireType::Varint, &mut run, out, depth)?;
                }
                return Ok(());
            };
            let wire = natural_wire_type(s);
            while !run.is_empty() {
                comma(out, items);
                scalar(s, wire, &mut run, out)?;
            }
            return Ok(());
        }
        comma(out, items);
        self.value(f.shape, wire, buf, out, depth)
    }

    fn value(
        &self,
        shape: Shape,
        wire: WireType,
        buf: &mut &[u8],
        out: &mut Vec<u8>,
        depth: u32,
    ) -> Result<(), Fallback> {
        match shape {
            Shape::Scalar(s) => scalar(s, wire, buf, out),
            Shape::Enum(e) => {
                let mut n = 0i32;
                encoding::int32::merge(wire, &mut n, buf, DecodeContext::default())?;
                self.enum_value(&self.enums[e], n, out);
                Ok(())
            }
            Shape::Message(t) => {
                check_delimited(wire)?;
                let inner = delimited(buf)?;
                self.message(t, inner, out, depth + 1)
            }
            Shape::Timestamp => {
                check_delimited(wire)?;
                let ts = prost_types::Timestamp::decode(delimited(buf)?)?;
                if !TIMESTAMP_SECONDS.contains(&ts.seconds) {
                    return Err(Fallback);
                }
                // RFC 3339 needs no escaping.
                let _ = write!(out, "\"{ts}\"");
                Ok(())
            }
        }
    }

    fn enum_value(&self, e: &Enum, n: i32, out: &mut Vec<u8>) {
        if e.null {
            out.extend_from_slice(b"null");
        } else if let Ok(i) = e.names.binary_search_by_key(&n, |(k, _)| *k) {
            out.extend_from_slice(&e.names[i].1);
        } else {
            let _ = CompactFormatter.write_i32(out, n);
        }
    }
}

/// A Timestamp type as prost-types decodes it: `int64 seconds = 1` and
/// `int32 nanos = 2`, nothing else.
fn is_plain_timestamp(m: &MessageDescriptor) -> bool {
    let fields: Vec<_> = m
        .fields()
        .map(|f| (f.number(), f.name().to_string(), f.kind(), f.is_list()))
        .collect();
    fields
        == [
            (1, "seconds".to_string(), Kind::Int64, false),
            (2, "nanos".to_string(), Kind::Int32, false),
        ]
}

fn key(f: &Field, out: &mut Vec<u8>, first: &mut bool) {
    if !std::mem::take(first) {
        out.push(b',');
    }
    out.extend_from_slice(&f.key);
}

fn comma(out: &mut Vec<u8>, items: &mut usize) {
    if *items > 0 {
        out.push(b',');
    }
    *items += 1;
}

fn check_delimited(wire: WireType) -> Result<(), Fallback> {
    encoding::check_wire_type(WireType::LengthDelimited, wire)?;
    Ok(())
}

/// The bytes of a length-delimited record (its length already read off
/// `buf` is the varint prost writes before them).
fn delimited<'a>(buf: &mut &'a [u8]) -> Result<&'a [u8], Fallback> {
    let len = encoding::decode_varint(buf)?;
    let len = usize::try_from(len).map_err(|_| Fallback)?;
    if len > buf.len() {
        return Err(Fallback);
    }
    let (inner, rest) = buf.split_at(len);
    *buf = rest;
    Ok(inner)
}

/// The wire type of one element of a packed run.
fn natural_wire_type(s: Scalar) -> WireType {
    match s {
        Scalar::Double | Scalar::Fixed64 | Scalar::Sfixed64 => WireType::SixtyFourBit,
        Scalar::Float | Scalar::Fixed32 | Scalar::Sfixed32 => WireType::ThirtyTwoBit,
        Scalar::String | Scalar::Bytes => WireType::LengthDelimited,
        _ => WireType::Varint,
    }
}

/// Decodes one scalar with prost's function for its kind (which checks the
/// wire type) and writes it as prost-reflect does.
fn scalar(s: Scalar, wire: WireType, buf: &mut &[u8], out: &mut Vec<u8>) -> Result<(), Fallback> {
    let ctx = DecodeContext::default;
    let mut fmt = CompactFormatter;
    macro_rules! number {
        ($module:ident, $ty:ty, $write:ident) => {{
            let mut v: $ty = Default::default();
            encoding::$module::merge(wire, &mut v, buf, ctx())?;
            let _ = fmt.$write(out, v);
        }};
    }
    match s {
        Scalar::Double => {
            let mut v = 0f64;
            encoding::double::merge(wire, &mut v, buf, ctx())?;
            if v.is_finite() {
                let _ = fmt.write_f64(out, v);
            } else {
                out.extend_from_slice(non_finite(v > 0.0, v.is_nan()));
            }
        }
        Scalar::Float => {
            let mut v = 0f32;
            encoding::float::merge(wire, &mut v, buf, ctx())?;
            if v.is_finite() {
                let _ = fmt.write_f32(out, v);
            } else {
                out.extend_from_slice(non_finite(v > 0.0, v.is_nan()));
            }
        }
        Scalar::Int32 => number!(int32, i32, write_i32),
        Scalar::Int64 => number!(int64, i64, write_i64),
        Scalar::Uint32 => number!(uint32, u32, write_u32),
        Scalar::Uint64 => number!(uint64, u64, write_u64),
        Scalar::Sint32 => number!(sint32, i32, write_i32),
        Scalar::Sint64 => number!(sint64, i64, write_i64),
        Scalar::Fixed32 => number!(fixed32, u32, write_u32),
        Scalar::Fixed64 => number!(fixed64, u64, write_u64),
        Scalar::Sfixed32 => number!(sfixed32, i32, write_i32),
        Scalar::Sfixed64 => number!(sfixed64, i64, write_i64),
        Scalar::Bool => number!(bool, bool, write_bool),
        Scalar::String => {
            check_delimited(wire)?;
            let s = std::str::from_utf8(delimited(buf)?).map_err(|_| Fallback)?;
            let _ = serde_json::to_writer(&mut *out, s);
        }
        Scalar::Bytes => {
            check_delimited(wire)?;
            let b = delimited(buf)?;
            let _ = write!(out, "\"{}\"", Base64Display::new(b, &BASE64_STANDARD));
        }
    }
    Ok(())
}

/// prost-reflect's strings for the floats JSON has no number for.
fn non_finite(positive: bool, nan: bool) -> &'static [u8] {
    if nan {
        b"\"NaN\""
    } else if positive {
        b"\"Infinity\""
    } else {
        b"\"-Infinity\""
    }
}
