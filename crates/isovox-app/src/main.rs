//! `isovox-desktop`: the desktop app as a binary of its own crate, so the app's tests can start
//! it (`CARGO_BIN_EXE_isovox-desktop`); `cargo run --release` at the repository root runs the
//! same app as `isovox-app`.

fn main() -> std::process::ExitCode {
    isovox_app::main_with_args()
}
