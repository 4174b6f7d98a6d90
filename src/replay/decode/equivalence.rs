//! The direct transcoder held to prost-reflect, the reference: random
//! messages of this crate's schemas and of a schema with every kind the
//! direct path takes on, encoded as prost-reflect encodes them, unpacked,
//! out of order, cut short and with bytes flipped. Whenever the direct path
//! writes a message it must write the reference's bytes; when it hands one
//! back it must leave the buffer as it was; and it must take every
//! canonically encoded message the reference can write.

use prost::Message as _;
use prost::bytes::Bytes;
use prost::encoding::{self, WireType};
use prost_reflect::{DescriptorPool, DynamicMessage, Kind, MessageDescriptor, Value};
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, EnumDescriptorProto, EnumValueDescriptorProto, FieldDescriptorProto,
    FileDescriptorProto, FileDescriptorSet, MessageOptions, OneofDescriptorProto,
};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::direct::{Fallback, Transcoder};
use crate::record::{
    FILE_DESCRIPTOR_SET, SCHEMA_KEYPHASOR, SCHEMA_PROBES, SCHEMA_REVOLUTION, SCHEMA_TRUTH_CRACK,
    SCHEMA_TRUTH_STATE,
};

const OURS: [&str; 5] = [
    SCHEMA_PROBES,
    SCHEMA_KEYPHASOR,
    SCHEMA_REVOLUTION,
    SCHEMA_TRUTH_STATE,
    SCHEMA_TRUTH_CRACK,
];

/// The reference's JSON of `bytes`, or None where it cannot write one.
fn reference(desc: &MessageDescriptor, bytes: &[u8]) -> Option<Vec<u8>> {
    let m = DynamicMessage::decode(desc.clone(), bytes).ok()?;
    let mut out = Vec::new();
    m.serialize_with_options(
        &mut serde_json::Serializer::new(&mut out),
        &super::serialize_options(),
    )
    .ok()?;
    Some(out)
}

/// Checks the direct path on `bytes` against the reference; true if it
/// wrote the message.
fn check(desc: &MessageDescriptor, t: &Transcoder, bytes: &[u8]) -> bool {
    let mut out = b"before".to_vec();
    match t.write(bytes, &mut out) {
        Ok(()) => {
            let expected = reference(desc, bytes).unwrap_or_else(|| {
                panic!(
                    "direct wrote {} where the reference fails, for {bytes:02x?}",
                    String::from_utf8_lossy(&out[6..])
                )
            });
            assert_eq!(
                String::from_utf8_lossy(&out[6..]),
                String::from_utf8_lossy(&expected),
                "{} from {bytes:02x?}",
                desc.full_name()
            );
            true
        }
        Err(Fallback) => {
            assert_eq!(out, b"before", "a fallback leaves the buffer as it was");
            false
        }
    }
}

fn ours(name: &str) -> MessageDescriptor {
    DescriptorPool::decode(FILE_DESCRIPTOR_SET)
        .unwrap()
        .get_message_by_name(name)
        .unwrap()
}

fn field(name: &str, number: i32, ty: Type, repeated: bool) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.into()),
        number: Some(number),
        label: Some(if repeated {
            Label::Repeated
        } else {
            Label::Optional
        } as i32),
        r#type: Some(ty as i32),
        ..Default::default()
    }
}

fn typed(mut f: FieldDescriptorProto, type_name: &str) -> FieldDescriptorProto {
    f.type_name = Some(type_name.into());
    f
}

const SCALARS: [Type; 15] = [
    Type::Double,
    Type::Float,
    Type::Int32,
    Type::Int64,
    Type::Uint32,
    Type::Uint64,
    Type::Sint32,
    Type::Sint64,
    Type::Fixed32,
    Type::Fixed64,
    Type::Sfixed32,
    Type::Sfixed64,
    Type::Bool,
    Type::String,
    Type::Bytes,
];

/// `test.v1.All`: one field of every scalar kind, an enum, a nested message
/// and a Timestamp, each singular (numbers 1 to 18) and repeated (21 to
/// 38), and itself (40); `test.v1.Inner` holds a few of them again.
fn test_file(syntax: &str, extra: impl FnOnce(&mut DescriptorProto)) -> MessageDescriptor {
    let mut all = DescriptorProto {
        name: Some("All".into()),
        ..Default::default()
    };
    for (i, ty) in SCALARS.iter().enumerate() {
        let name = ty.as_str_name().trim_start_matches("TYPE_").to_lowercase();
        all.field
            .push(field(&format!("f_{name}"), i as i32 + 1, *ty, false));
        all.field
            .push(field(&format!("r_{name}"), i as i32 + 21, *ty, true));
    }
    for (name, number, ty, type_name) in [
        ("color", 16, Type::Enum, ".test.v1.Color"),
        ("inner", 17, Type::Message, ".test.v1.Inner"),
        ("when", 18, Type::Message, ".google.protobuf.Timestamp"),
    ] {
        all.field.push(typed(
            field(&format!("f_{name}"), number, ty, false),
            type_name,
        ));
        all.field.push(typed(
            field(&format!("r_{name}"), number + 20, ty, true),
            type_name,
        ));
    }
    all.field.push(typed(
        field("child", 40, Type::Message, false),
        ".test.v1.All",
    ));
    extra(&mut all);
    let inner = DescriptorProto {
        name: Some("Inner".into()),
        field: vec![
            field("x", 1, Type::Int32, false),
            field("s", 2, Type::String, false),
            field("d", 3, Type::Double, true),
            typed(field("c", 4, Type::Enum, false), ".test.v1.Color"),
        ],
        ..Default::default()
    };
    let color = EnumDescriptorProto {
        name: Some("Color".into()),
        value: [("COLOR_UNSPECIFIED", 0), ("RED", 1), ("BLUE", 5)]
            .into_iter()
            .map(|(n, v)| EnumValueDescriptorProto {
                name: Some(n.into()),
                number: Some(v),
                ..Default::default()
            })
            .collect(),
        ..Default::default()
    };
    let file = FileDescriptorProto {
        name: Some("test/all.proto".into()),
        package: Some("test.v1".into()),
        dependency: vec!["google/protobuf/timestamp.proto".into()],
        message_type: vec![all, inner],
        enum_type: vec![color],
        syntax: Some(syntax.into()),
        ..Default::default()
    };
    let ours = FileDescriptorSet::decode(FILE_DESCRIPTOR_SET).unwrap();
    let timestamp = ours
        .file
        .into_iter()
        .find(|f| f.name() == "google/protobuf/timestamp.proto")
        .unwrap();
    DescriptorPool::from_file_descriptor_set(FileDescriptorSet {
        file: vec![timestamp, file],
    })
    .unwrap()
    .get_message_by_name("test.v1.All")
    .unwrap()
}

fn all() -> MessageDescriptor {
    test_file("proto3", |_| {})
}

fn pick<T: Copy>(rng: &mut impl Rng, xs: &[T]) -> T {
    xs[rng.random_range(0..xs.len())]
}

fn f32_value(rng: &mut impl Rng) -> f32 {
    match rng.random_range(0..4) {
        0 => pick(
            rng,
            &[
                0.0,
                -0.0,
                f32::NAN,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::MIN_POSITIVE,
                1e-45,
                f32::MAX,
                -10.0,
            ],
        ),
        1 => f32::from_bits(rng.random()),
        _ => rng.random_range(-24.0..0.0),
    }
}

fn f64_value(rng: &mut impl Rng) -> f64 {
    match rng.random_range(0..4) {
        0 => pick(
            rng,
            &[
                0.0,
                -0.0,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                5e-324,
                f64::MAX,
                1e21,
                1e-7,
            ],
        ),
        1 => f64::from_bits(rng.random()),
        _ => rng.random_range(-1e3..1e3),
    }
}

fn int<T: Copy>(rng: &mut impl Rng, small: T, extremes: [T; 2], any: T) -> T {
    match rng.random_range(0..3) {
        0 => small,
        1 => pick(rng, &extremes),
        _ => any,
    }
}

fn value(kind: &Kind, rng: &mut ChaCha8Rng, depth: u32) -> Value {
    match kind {
        Kind::Double => Value::F64(f64_value(rng)),
        Kind::Float => Value::F32(f32_value(rng)),
        Kind::Int32 | Kind::Sint32 | Kind::Sfixed32 => {
            let small = rng.random_range(-3..300);
            let any = rng.random();
            Value::I32(int(rng, small, [i32::MIN, i32::MAX], any))
        }
        Kind::Int64 | Kind::Sint64 | Kind::Sfixed64 => {
            let small = rng.random_range(-3..300);
            let any = rng.random();
            Value::I64(int(rng, small, [i64::MIN, i64::MAX], any))
        }
        Kind::Uint32 | Kind::Fixed32 => {
            let small = rng.random_range(0..300);
            let any = rng.random();
            Value::U32(int(rng, small, [0, u32::MAX], any))
        }
        Kind::Uint64 | Kind::Fixed64 => {
            let small = rng.random_range(0..300);
            let any = rng.random();
            Value::U64(int(rng, small, [0, u64::MAX], any))
        }
        Kind::Bool => Value::Bool(rng.random()),
        Kind::String => Value::String(
            pick(
                rng,
                &[
                    "",
                    "gfc",
                    "a \"quoted\" \\ back\nslash",
                    "\u{1}\u{1f}é😀",
                    "/rig/probes",
                ],
            )
            .into(),
        ),
        Kind::Bytes => {
            let n = rng.random_range(0..7);
            Value::Bytes(Bytes::from(
                (0..n).map(|_| rng.random::<u8>()).collect::<Vec<_>>(),
            ))
        }
        Kind::Enum(_) => Value::EnumNumber(pick(rng, &[0, 1, 5, 7, -2])),
        Kind::Message(m) if m.full_name() == "google.protobuf.Timestamp" => {
            let mut ts = DynamicMessage::new(m.clone());
            // Now and then out of the range RFC 3339 can write.
            let seconds = match rng.random_range(0..8) {
                0 => pick(rng, &[-62_135_596_801, 253_402_300_800, i64::MIN]),
                1 => pick(rng, &[-62_135_596_800, 253_402_300_799, 0]),
                _ => rng.random_range(-1_000_000_000..4_000_000_000),
            };
            ts.set_field_by_name("seconds", Value::I64(seconds));
            let nanos = pick(rng, &[0, 1, 500_000_000, 999_999_999, 22_220_851]);
            ts.set_field_by_name("nanos", Value::I32(nanos));
            Value::Message(ts)
        }
        Kind::Message(m) => Value::Message(message(m, rng, depth + 1)),
    }
}

/// A random message: each field set or not, lists of 0 to 4 elements.
fn message(desc: &MessageDescriptor, rng: &mut ChaCha8Rng, depth: u32) -> DynamicMessage {
    let mut m = DynamicMessage::new(desc.clone());
    for f in desc.fields() {
        let nested = matches!(f.kind(), Kind::Message(_));
        if rng.random_range(0..3) == 0 || (nested && depth >= 3) {
            continue;
        }
        let v = if f.is_list() {
            let n = rng.random_range(0..5);
            Value::List((0..n).map(|_| value(&f.kind(), rng, depth)).collect())
        } else {
            value(&f.kind(), rng, depth)
        };
        m.set_field(&f, v);
    }
    m
}

/// The records of a message's wire bytes, each whole.
fn records(mut bytes: &[u8]) -> Vec<&[u8]> {
    let mut out = Vec::new();
    while !bytes.is_empty() {
        let start = bytes;
        let (number, wire) = encoding::decode_key(&mut bytes).unwrap();
        encoding::skip_field(wire, number, &mut bytes, Default::default()).unwrap();
        out.push(&start[..start.len() - bytes.len()]);
    }
    out
}

/// Timestamps of a message in range, so that the reference can write it.
fn writable(desc: &MessageDescriptor, bytes: &[u8]) -> bool {
    reference(desc, bytes).is_some()
}

fn exercise(desc: &MessageDescriptor, seeds: std::ops::Range<u64>) {
    let t = Transcoder::new(desc).unwrap_or_else(|| panic!("{} is taken on", desc.full_name()));
    let (mut canonical, mut taken) = (0, 0);
    for seed in seeds {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let bytes = message(desc, &mut rng, 0).encode_to_vec();
        if writable(desc, &bytes) {
            canonical += 1;
            taken += usize::from(check(desc, &t, &bytes));
        } else {
            assert!(!check(desc, &t, &bytes), "seed {seed}");
        }
        // Records shuffled: fields out of number order.
        let mut shuffled = records(&bytes);
        for i in (1..shuffled.len()).rev() {
            shuffled.swap(i, rng.random_range(0..=i));
        }
        check(desc, &t, &shuffled.concat());
        // A record repeated: for a singular field the last one wins.
        if let Some(r) = shuffled.first() {
            check(desc, &t, &[&bytes[..], r].concat());
        }
        // Cut short, and a byte changed.
        if !bytes.is_empty() {
            check(desc, &t, &bytes[..rng.random_range(0..bytes.len())]);
            let mut flipped = bytes.clone();
            let at = rng.random_range(0..flipped.len());
            flipped[at] ^= 1 << rng.random_range(0..8);
            check(desc, &t, &flipped);
            flipped[at] = rng.random();
            check(desc, &t, &flipped);
        }
    }
    assert!(canonical > 0);
    assert_eq!(
        taken,
        canonical,
        "{}: the direct path takes every canonical message the reference writes",
        desc.full_name()
    );
}

#[test]
fn our_schemas_match_the_reference() {
    for name in OURS {
        exercise(&ours(name), 0..300);
    }
}

#[test]
fn every_kind_matches_the_reference() {
    exercise(&all(), 0..3000);
}

#[test]
fn empty_messages_write_every_default() {
    let desc = all();
    let t = Transcoder::new(&desc).unwrap();
    assert!(check(&desc, &t, &[]));
    let mut out = Vec::new();
    t.write(&[], &mut out).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["f_double"], 0.0);
    assert_eq!(v["f_string"], "");
    assert_eq!(v["f_color"], "COLOR_UNSPECIFIED");
    assert_eq!(v["r_float"], serde_json::json!([]));
    assert!(v.get("f_inner").is_none(), "messages only when present");
}

#[test]
fn unpacked_and_split_runs_match_the_reference() {
    let desc = ours(SCHEMA_PROBES);
    let t = Transcoder::new(&desc).unwrap();
    let a = [-10.25f32, f32::NAN, 3.5e-7, -0.0];
    let mut bytes = Vec::new();
    encoding::uint64::encode(2, &500, &mut bytes);
    // probe_a as four unpacked elements, probe_b as two packed runs.
    for v in &a {
        encoding::float::encode(4, v, &mut bytes);
    }
    encoding::float::encode_packed(5, &a[..1], &mut bytes);
    encoding::float::encode_packed(5, &a[1..], &mut bytes);
    assert!(check(&desc, &t, &bytes));
    let mut out = Vec::new();
    t.write(&bytes, &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(
        text.contains("\"probe_a\":[-10.25,\"NaN\",3.5e-7,-0.0],\"probe_b\":[-10.25,\"NaN\",3.5e-7,-0.0],\"probe_c\":[]"),
        "{text}"
    );
    // A packed run whose length is not whole floats is the reference's to refuse.
    let mut bad = Vec::new();
    encoding::encode_key(4, WireType::LengthDelimited, &mut bad);
    encoding::encode_varint(3, &mut bad);
    bad.extend_from_slice(&[0, 0, 0]);
    assert!(!check(&desc, &t, &bad));
}

#[test]
fn schemas_beyond_the_direct_path_are_left_to_the_reference() {
    let refused = |what: &str, d: &MessageDescriptor| {
        assert!(Transcoder::new(d).is_none(), "{what}");
    };
    refused("proto2", &test_file("proto2", |_| {}));
    refused(
        "a oneof",
        &test_file("proto3", |m| {
            m.oneof_decl.push(OneofDescriptorProto {
                name: Some("either".into()),
                ..Default::default()
            });
            m.field[0].oneof_index = Some(0);
        }),
    );
    refused(
        "proto3 optional",
        &test_file("proto3", |m| {
            m.oneof_decl.push(OneofDescriptorProto {
                name: Some("_f_double".into()),
                ..Default::default()
            });
            m.field[0].oneof_index = Some(0);
            m.field[0].proto3_optional = Some(true);
        }),
    );
    refused(
        "a map",
        &test_file("proto3", |m| {
            m.nested_type.push(DescriptorProto {
                name: Some("TagsEntry".into()),
                field: vec![
                    field("key", 1, Type::String, false),
                    field("value", 2, Type::String, false),
                ],
                options: Some(MessageOptions {
                    map_entry: Some(true),
                    ..Default::default()
                }),
                ..Default::default()
            });
            m.field.push(typed(
                field("tags", 50, Type::Message, true),
                ".test.v1.All.TagsEntry",
            ));
        }),
    );
    let ts = ours(SCHEMA_PROBES)
        .parent_pool()
        .get_message_by_name("google.protobuf.Timestamp")
        .unwrap();
    refused("a well-known type at the root", &ts);
    for name in OURS {
        assert!(Transcoder::new(&ours(name)).is_some(), "{name}");
    }
}
