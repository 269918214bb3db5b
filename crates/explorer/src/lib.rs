//! The terminal explorer: a pure application state ([`app`]) updated by messages from its
//! simulation, optimizer and sweep workers, and its rendering and event loop ([`tui`]).
#![warn(missing_docs)]

pub mod app;
pub mod tui;
