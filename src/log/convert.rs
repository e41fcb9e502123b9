//! Conversions between the domain types and the protobuf messages of the log, written
//! once in both directions.
