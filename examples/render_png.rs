//! A scene file rendered to a PNG through the render facade, on any adapter (no display needed):
//! `cargo run --example render_png -- [SCENE.toml] [-o OUT.png]` (default: the embedded twisted
//! bar, `render.png`).
use isovox::core::scene::Scene;
use isovox::{RenderParams, Renderer, gpu::GpuContext};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args
        .iter()
        .position(|a| a == "-o")
        .and_then(|i| args.get(i + 1));
    let out = out.map_or("render.png", String::as_str);
    let scene = match args.first().filter(|a| *a != "-o") {
        Some(path) => Scene::load(path)?,
        None => Scene::default_scene(),
    };
    let model = std::sync::Arc::new(scene.load_model()?.model);
    let mut renderer = Renderer::new(&GpuContext::headless()?, model.clone())?;
    let params = RenderParams::from_scene(&scene, &model, scene.camera.resolution)?;
    let frame = renderer.render(&params)?.frame;
    let (width, height, data) = (frame.width, frame.height, frame.rgba);
    isovox_eval::RgbaImage {
        width,
        height,
        data,
    }
    .write_png(out)?;
    println!("{out}: {width}x{height}, {}", params.method);
    Ok(())
}
