//! The log's protobuf message types (`schemas/vesipair/v1/*.proto`, compiled by build.rs)
//! and the FileDescriptorSet written as their schema data.

#[allow(clippy::all, missing_docs)]
pub mod v1 {
    include!(concat!(env!("OUT_DIR"), "/vesipair.v1.rs"));
}

/// Serialized `google.protobuf.FileDescriptorSet` of every vesipair schema, imports
/// included: the schema data of each vesipair channel (encoding `protobuf`).
pub const DESCRIPTOR_SET: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/vesipair_descriptor_set.bin"));

/// Package of the vesipair messages; a channel's schema name is `PACKAGE.MessageName`.
pub const PACKAGE: &str = "vesipair.v1";

/// Version recorded in every log: crate version and git description.
pub fn code_version() -> String {
    format!(
        "vesipair {} ({})",
        env!("CARGO_PKG_VERSION"),
        env!("VESIPAIR_GIT_DESCRIBE")
    )
}

impl From<crate::mesh::Vec3> for v1::Vec3 {
    fn from(v: crate::mesh::Vec3) -> Self {
        v1::Vec3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<v1::Vec3> for crate::mesh::Vec3 {
    fn from(v: v1::Vec3) -> Self {
        crate::mesh::Vec3::new(v.x, v.y, v.z)
    }
}
