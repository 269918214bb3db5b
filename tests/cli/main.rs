//! The program as a user meets it, and the design layer under it: the command line (outputs,
//! exit codes, messages), files, figures, fit, optimize, robust, scale-out (Slurm on a one-node
//! cluster of its own too), studies, sweeps, units, the golden outputs, the floors of the
//! workspace and the shared runner of the binary.
//! One test binary, so that a change links it once; each former test file is a module, which
//! prefixes its tests' names (`cargo test --release --test cli golden`).

mod architecture;
mod cli;
mod evaluator;
mod figures;
mod files;
mod fit;
mod golden;
mod optimize;
mod robust;
mod runner;
mod scaleout;
mod slurm;
mod study;
mod sweep;
mod units;

/// The binary these tests run.
mod support {
    stickslip_test_support::stickslip_binary!();
}
