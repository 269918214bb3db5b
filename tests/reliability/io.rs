//! Reliability reproducers: io.

#[allow(unused_imports)]
use super::support;
