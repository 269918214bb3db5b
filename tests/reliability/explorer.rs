//! Reliability reproducers: explorer.

#[allow(unused_imports)]
use super::support;
