//! Compiles the recording schemas (proto/crackrig/v1/crackrig.proto) with
//! protox, a pure-Rust protobuf compiler (no protoc needed), then:
//!
//! - generates the Rust message types with prost-build (`crackrig.v1.rs` in
//!   OUT_DIR, included by `src/record/mod.rs`);
//! - writes `crackrig_descriptor.bin`, the serialized FileDescriptorSet of the
//!   schema file and its imports (google/protobuf/timestamp.proto) without
//!   source info, which the MCAP writer embeds as every channel's schema data
//!   so that other readers can decode the messages without our code.

use std::path::PathBuf;

use protox::prost::Message as _;

const PROTO_ROOT: &str = "proto";
const PROTO_FILE: &str = "crackrig/v1/crackrig.proto";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let manifest_dir = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR")?);
    let out_dir = PathBuf::from(std::env::var("OUT_DIR")?);
    let root = manifest_dir.join(PROTO_ROOT);
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed={}", root.join(PROTO_FILE).display());

    // With source info, so that the generated types carry the .proto comments.
    let fds = protox::Compiler::new([&root])?
        .include_source_info(true)
        .include_imports(true)
        .open_file(PROTO_FILE)?
        .file_descriptor_set();

    // The embedded copy: the same descriptors without source locations and
    // comments (they would only make every file larger).
    let mut embedded = fds.clone();
    for file in &mut embedded.file {
        file.source_code_info = None;
    }
    std::fs::write(
        out_dir.join("crackrig_descriptor.bin"),
        embedded.encode_to_vec(),
    )?;

    prost_build::Config::new()
        .enable_type_names()
        .out_dir(&out_dir)
        .compile_fds(fds)?;
    Ok(())
}
