//! Generates the tonic/prost code and the descriptor set for server reflection.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let protoc = protoc_bin_vendored::protoc_bin_path()?;
    // SAFETY: build scripts are single-threaded; prost-build reads PROTOC.
    unsafe { std::env::set_var("PROTOC", protoc) };
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?);
    let protos =
        ["kestrel/v1/common.proto", "kestrel/v1/mission.proto", "kestrel/v1/agent.proto", "kestrel/v1/job.proto"];
    tonic_prost_build::configure()
        .file_descriptor_set_path(out.join("kestrel_descriptor.bin"))
        // A request that does not parse is INVALID_ARGUMENT, not INTERNAL (src/codec.rs).
        .codec_path("crate::codec::KestrelCodec")
        .compile_protos(&protos, &["."])?;
    for p in protos {
        println!("cargo:rerun-if-changed={p}");
    }
    Ok(())
}
