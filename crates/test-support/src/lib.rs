//! What the workspace's tests and benchmarks share, written once: the designs (the paper's box,
//! the verified region, its corners, the heavy and long-stick designs), NSGA-II settings for
//! short runs, and the text of a rendered explorer screen.
#![warn(missing_docs)]

/// The shared designs and settings.
pub mod fixtures {
    pub use stickslip_design::fixtures::settings;
    pub use stickslip_engine::fixtures::*;
    pub use stickslip_explorer::app::fixtures::buffer_text;
}
