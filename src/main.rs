//! The `stickslip` binary: everything lives in the library's `cli` module.
fn main() -> std::process::ExitCode {
    stickslip::cli::main()
}
