//! The `distray` binary: a thin shell over [`distray::cli`].
fn main() -> std::process::ExitCode {
    distray::cli::main()
}
