//! Reliability reproducers: engine.

#[allow(unused_imports)]
use super::support;
