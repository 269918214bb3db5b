//! What the workspace's tests and benchmarks share, written once: the designs (the paper's box,
//! the verified region, its corners, the heavy and long-stick designs), NSGA-II settings for
//! short runs, the text of a rendered explorer screen, and a runner of the binary.
#![warn(missing_docs)]

pub mod run;

/// The shared designs and settings.
pub mod fixtures {
    pub use stickslip_design::fixtures::settings;
    pub use stickslip_engine::fixtures::*;
    pub use stickslip_explorer::app::fixtures::buffer_text;
}

/// Defines `BIN`, the path of the `stickslip` binary cargo built for the calling test binary,
/// and `stickslip()`, a [`run::Run`] of it. A macro because `env!("CARGO_BIN_EXE_stickslip")`
/// is defined only where the root package's tests are compiled, not in this crate.
#[macro_export]
macro_rules! stickslip_binary {
    () => {
        /// The `stickslip` binary cargo built for these tests.
        #[allow(dead_code)]
        pub const BIN: &str = env!("CARGO_BIN_EXE_stickslip");

        /// A run of [`BIN`], to be given its arguments, folder and input.
        #[allow(dead_code)]
        pub fn stickslip() -> $crate::run::Run {
            $crate::run::Run::new(BIN)
        }
    };
}
