//! The run log: its format (topics, schemas, the time mapping, the run status), the
//! protobuf types and their conversions to and from the domain types, the writer with
//! its viewer messages, the reader, the typed view that tools read, and resuming a run
//! from its last checkpoint. The writer and the reader share [`format`] and
//! [`convert`] and never import each other.

pub mod convert;
pub mod format;
pub mod integrity;
pub mod proto;
pub mod reader;
pub mod resume;
pub mod runlog;
mod viz;
mod write_thread;
pub mod writer;

#[cfg(test)]
mod tests;
