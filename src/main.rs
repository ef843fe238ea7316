//! `isovox-app`: the desktop app, what `cargo run --release` at the repository root opens (on
//! the embedded default scene, the twisted bar). Without a display it says so and points to the
//! CLI (`cargo run --release -p isovox-cli -- render -o twisted_bar.png`).

fn main() -> std::process::ExitCode {
    isovox_app::main_with_args()
}
