//! Reliability reproducers: optimize.

#[allow(unused_imports)]
use super::support;
