//! The typed view of a recorded run that offline tools read.
