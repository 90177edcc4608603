//! Virtual SO-101 servo bus (in progress).
