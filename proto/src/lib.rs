//! kestrel-proto: the `kestrel.v1` protocol (the `.proto` files beside this crate) and its
//! generated tonic/prost code. The only way between Kestrel's processes.
//!
//! Layout: [`v1`] the generated messages and services; [`status`] the mission and job statuses
//! with their one name table; `codec` the codec every service uses (a message that does not parse
//! is INVALID_ARGUMENT); `convert`, behind the `core` feature, the conversions to kestrel-core's
//! types that the server and workers share.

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
