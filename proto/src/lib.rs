//! kestrel-proto: the `kestrel.v1` protocol (the `.proto` files beside this crate) and its
//! generated tonic/prost code. The only way between Kestrel's processes.

/// Generated messages and services of package `kestrel.v1`.
pub mod v1 {
    #![allow(missing_docs, clippy::all, clippy::pedantic)]
    tonic::include_proto!("kestrel.v1");
}

mod codec;
pub mod status;

/// The encoded file descriptor set, for gRPC server reflection.
pub const FILE_DESCRIPTOR_SET: &[u8] = tonic::include_file_descriptor_set!("kestrel_descriptor");

#[cfg(feature = "core")]
pub mod convert;
