//! `isovox animate`: the frames of a video, one PNG per time level of an IFEM result
//! (`--levels`, every level by default) or per step of the camera orbiting the model
//! (`--orbit N`), rendered as `isovox render` renders one image (the same facade, scene and
//! flags), with `frames.txt` listing them and the `ffmpeg` line that joins them.
//!
//! The colours mean the same value in every frame: the transfer function's range is the
//! scene's `transfer_function.range` where it sets one, else the union of the field ranges of
//! the levels shown (one model's range for an orbit). Refitting per level would give each
//! frame its own colour scale, and a field that grows would look constant.

use crate::args::{FieldArgs, ImageArgs, parse_method};
use crate::cmd::render::StageBars;
use crate::input;
use crate::output;
use anyhow::{Context, Result, bail};
use glam::{DQuat, DVec3};
use isovox_core::Model;
use isovox_core::formats::ifem;
use isovox_core::scene::{Method, ModelSource, Scene, TfDomain, TransferFunctionSpec};
use isovox_gpu::{GpuContext, RenderParams, Renderer};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The most frames one run writes (`frame_%04d.png` names 10,000).
const MAX_FRAMES: i64 = 10_000;

#[derive(clap::Args, Debug)]
pub struct AnimateArgs {
    /// A scene (`.toml`), a model file (an IFEM `.hdf5` for levels; any model for an orbit) or
    /// `builtin:NAME`.
    pub input: String,
    /// The directory the frames go to (created): `frame_0000.png`, `frame_0001.png`, ... and
    /// `frames.txt`.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Time levels `A..B` (both included), `A..`, `..B` or `A`: a frame per level of the field
    /// in that range (default: every level). Both ends given must be levels of the field.
    #[arg(long, value_parser = parse_levels, conflicts_with_all = ["orbit", "level"])]
    pub levels: Option<LevelRange>,
    /// N frames of the camera orbiting the model: a full turn about the camera's up axis
    /// through its target, at the scene's level (`--level`; default: the first).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_FRAMES))]
    pub orbit: Option<u32>,
    /// The method, as `isovox render --method` (default: the scene's).
    #[arg(long, value_parser = parse_method)]
    pub method: Option<Method>,
    #[command(flatten)]
    pub image: ImageArgs,
    /// Sampling distance ds in model units (default: the scene's).
    #[arg(long, allow_hyphen_values = true)]
    pub step: Option<f64>,
    /// Burn the colour legend into every frame (the same in each: the range is fixed).
    #[arg(long)]
    pub legend: bool,
    /// Frames per second of the video the closing `ffmpeg` line makes.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=240))]
    pub fps: u32,
    #[command(flatten)]
    pub field: FieldArgs,
}

/// `--levels`: the first and last level, each open where not given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LevelRange {
    pub first: Option<usize>,
    pub last: Option<usize>,
}

/// `A..B`, `A..=B`, `A..`, `..B`, `..` or `A`.
pub fn parse_levels(s: &str) -> Result<LevelRange, String> {
    let number = |t: &str| -> Result<Option<usize>, String> {
        let t = t.trim();
        if t.is_empty() {
            return Ok(None);
        }
        t.parse()
            .map(Some)
            .map_err(|_| format!("'{t}' is not a level (a whole number >= 0)"))
    };
    let Some((a, b)) = s.split_once("..") else {
        let level = number(s)?.ok_or("no level given (A..B, A.., ..B or A)")?;
        return Ok(LevelRange {
            first: Some(level),
            last: Some(level),
        });
    };
    let (first, last) = (number(a)?, number(b.strip_prefix('=').unwrap_or(b))?);
    if let (Some(f), Some(l)) = (first, last)
        && l < f
    {
        return Err(format!(
            "'{s}': the last level {l} comes before the first {f}"
        ));
    }
    Ok(LevelRange { first, last })
}

/// What one frame shows besides the scene: a level, or the camera turned by an angle.
#[derive(Clone, Copy, Debug)]
enum Step {
    Level(usize),
    Degrees(f64),
}

/// The frames written so far, the shared render state and what `frames.txt` says.
struct Frames {
    dir: PathBuf,
    ctx: GpuContext,
    size: [u32; 2],
    legend: bool,
    /// `frames.txt`'s lines after its header.
    lines: Vec<String>,
    total: usize,
}

pub fn run(args: &AnimateArgs) -> Result<()> {
    let input = args.input.as_str();
    let field = field_args(args)?;
    let (mut scene, model, warnings) =
        input::scene_for(input, &field).with_context(|| format!("cannot load {input}"))?;
    input::warn(&warnings);
    if model.blocks.is_empty() {
        bail!("{input}: the model has no blocks");
    }
    apply_flags(args, &mut scene, &model)?;
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let mut frames = Frames {
        dir: args.output.clone(),
        ctx: GpuContext::headless()?,
        size: args.image.size.unwrap_or(scene.camera.resolution),
        legend: scene.render.legend,
        lines: Vec::new(),
        total: 0,
    };
    let (what, column, range_note) = match args.orbit {
        Some(n) => orbit(args, &mut frames, &scene, model, n)?,
        None => levels(args, &mut frames, &mut scene, model)?,
    };
    let list = frames.dir.join("frames.txt");
    let text = format!(
        "# isovox animate {input}: {what}; colour range {range_note}\n# file frame {column}\n{}",
        frames.lines.join("")
    );
    std::fs::write(&list, text).with_context(|| format!("cannot write {}", list.display()))?;
    let [w, h] = frames.size;
    println!(
        "{}: {} of {w}x{h}, {} (step {:.5}) on {}",
        list.display(),
        count(frames.lines.len()),
        scene.render.method.name(),
        scene.render.step,
        frames.ctx.describe()
    );
    println!("make a video: {}", ffmpeg_line(&frames.dir, args.fps));
    Ok(())
}

/// The field flags for an IFEM result: the field named where the file holds only one, and
/// the level the first frame shows (the first of `--levels`, else the first), so that the
/// model loaded first is a frame's.
fn field_args(args: &AnimateArgs) -> Result<FieldArgs> {
    let mut field = args.field.clone();
    let path = Path::new(&args.input);
    if !is_hdf5(path) {
        return Ok(field);
    }
    if field.field.is_none() {
        let mut names: Vec<String> = ifem::list_fields(path)?
            .into_iter()
            .map(|f| f.name)
            .collect();
        names.sort_unstable();
        names.dedup();
        if let [one] = names.as_slice() {
            field.field = Some(one.clone());
        }
    }
    if let (Some(name), None) = (&field.field, field.level) {
        let all = ifem::field_levels(path, name)?;
        let first = args.levels.and_then(|r| r.first);
        field.level = first.filter(|l| all.contains(l)).or(all.first().copied());
    }
    Ok(field)
}

fn is_hdf5(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("hdf5") || e.eq_ignore_ascii_case("h5"))
}

/// The method, step, grid and legend flags applied to the scene.
fn apply_flags(args: &AnimateArgs, scene: &mut Scene, model: &Model) -> Result<()> {
    if let Some(m) = args.method {
        scene.render.method = m;
    }
    if let Some(s) = args.step {
        let min = 1e-6 * model.size();
        if !(s.is_finite() && s >= min) {
            bail!(
                "--step {s}: the sampling distance must be a number of at least {min:.3e} (1e-6 of the model size, where the GPU's f32 marching still advances)"
            );
        }
        scene.render.step = s;
    }
    if let Some(grid) = args.image.grid {
        let [nx, ny, nz] = input::grid_resolution(Some(grid), scene);
        scene.render.voxel_resolution = isovox_core::scene::VoxelResolution::PerAxis([nx, ny, nz]);
    }
    scene.render.legend |= args.legend;
    Ok(())
}

/// `--orbit N`: one model, one renderer, the eye turned by 360/N degrees per frame about the
/// camera's up axis through its target. Returns what `frames.txt`'s header says.
fn orbit(
    args: &AnimateArgs,
    frames: &mut Frames,
    scene: &Scene,
    model: Model,
    n: u32,
) -> Result<(String, &'static str, String)> {
    let range_note = match fixed_range(scene) {
        Some(why) => why,
        None => "the model's field range (one model in every frame)".to_string(),
    };
    let model = Arc::new(model);
    let range = frame_range(scene, &model)?;
    println!(
        "animate: {n} frames orbiting {}; colour range [{}, {}]: {range_note}",
        args.input, range.0, range.1
    );
    let mut renderer = Renderer::new(&frames.ctx, model.clone())?;
    frames.total = n as usize;
    let target = DVec3::from_array(scene.camera.target);
    let up = DVec3::from_array(scene.camera.up).normalize();
    let eye = DVec3::from_array(scene.camera.eye) - target;
    for k in 0..n {
        let degrees = 360.0 * f64::from(k) / f64::from(n);
        let mut turned = scene.clone();
        let rotation = DQuat::from_axis_angle(up, degrees.to_radians());
        turned.camera.eye = (target + rotation * eye).to_array();
        frames.render(&mut renderer, &turned, &model, Step::Degrees(degrees))?;
    }
    let what = format!("an orbit in {n} frames about the camera's up axis");
    Ok((
        what,
        "angle_deg",
        format!("[{}, {}], {range_note}", range.0, range.1),
    ))
}

/// The time levels: the file's levels of the field in `--levels`, the colour range fixed over
/// them, a renderer per level (the geometry is the same, the field is not).
fn levels(
    args: &AnimateArgs,
    frames: &mut Frames,
    scene: &mut Scene,
    model: Model,
) -> Result<(String, &'static str, String)> {
    let Some((path, name)) = series_source(scene)? else {
        bail!(
            "{}: not an IFEM HDF5 result, so it has no time levels; --orbit N turns the camera instead",
            args.input
        );
    };
    let all = ifem::field_levels(&path, &name)?;
    let chosen = choose_levels(args.levels, &all, &path, &name)?;
    if chosen.len() == 1 && args.levels.is_none() {
        eprintln!(
            "warning: {}: field '{name}' has a single level ({}): one frame; --orbit N turns the camera",
            path.display(),
            chosen[0]
        );
    }
    let loaded_level = scene_level(scene).unwrap_or(all[0]);
    let range_note = match fixed_range(scene) {
        Some(why) => why,
        None => union_range(scene, &chosen, (loaded_level, &model))?,
    };
    let range = frame_range(scene, &model)?;
    let mut loaded = Some((loaded_level, model));
    let span = format!("{}..{}", chosen[0], chosen[chosen.len() - 1]);
    println!(
        "animate: {} of levels {span} of field '{name}' in {}; colour range [{}, {}]: {range_note}",
        count(chosen.len()),
        path.display(),
        range.0,
        range.1
    );
    frames.total = chosen.len();
    for &level in &chosen {
        let model = match loaded.take_if(|(l, _)| *l == level) {
            Some((_, m)) => m,
            None => load_level(scene, level)?,
        };
        let model = Arc::new(model);
        let mut renderer = Renderer::new(&frames.ctx, model.clone())?;
        set_level(scene, level);
        frames.render(&mut renderer, scene, &model, Step::Level(level))?;
    }
    let what = format!("levels {span} of field '{name}'");
    Ok((
        what,
        "level",
        format!("[{}, {}], {range_note}", range.0, range.1),
    ))
}

/// The IFEM file and field name of the scene's model, or `None` for a model without levels.
fn series_source(scene: &Scene) -> Result<Option<(PathBuf, String)>> {
    let ModelSource::File {
        path, field_name, ..
    } = scene.resolved_model()
    else {
        return Ok(None);
    };
    if !is_hdf5(&path) {
        return Ok(None);
    }
    let name = match field_name {
        Some(n) => n,
        None => {
            let fields = ifem::list_fields(&path)?;
            match fields.first() {
                Some(f) if fields.iter().all(|g| g.name == f.name) => f.name.clone(),
                _ => bail!(
                    "{}: the scene names no field (model.field_name) and the file holds several",
                    path.display()
                ),
            }
        }
    };
    Ok(Some((path, name)))
}

/// The levels `range` selects among `all` (the field's levels, ascending); an end given that is
/// not among them is an error listing them.
fn choose_levels(
    range: Option<LevelRange>,
    all: &[usize],
    path: &Path,
    name: &str,
) -> Result<Vec<usize>> {
    let range = range.unwrap_or(LevelRange {
        first: None,
        last: None,
    });
    for end in [range.first, range.last].into_iter().flatten() {
        if !all.contains(&end) {
            let list: Vec<String> = all.iter().map(usize::to_string).collect();
            bail!(
                "{}: --levels: field '{name}' has no level {end}; its levels are {}",
                path.display(),
                list.join(", ")
            );
        }
    }
    let chosen: Vec<usize> = all
        .iter()
        .copied()
        .filter(|l| range.first.is_none_or(|f| *l >= f) && range.last.is_none_or(|e| *l <= e))
        .collect();
    if chosen.is_empty() {
        bail!("{}: --levels selects no level", path.display());
    }
    Ok(chosen)
}

fn scene_level(scene: &Scene) -> Option<usize> {
    match &scene.model {
        ModelSource::File { level, .. } => *level,
        ModelSource::Builtin { .. } => None,
    }
}

fn set_level(scene: &mut Scene, to: usize) {
    if let ModelSource::File { level, .. } = &mut scene.model {
        *level = Some(to);
    }
}

fn load_level(scene: &Scene, level: usize) -> Result<Model> {
    let mut at = scene.clone();
    set_level(&mut at, level);
    let loaded = at
        .load_model()
        .with_context(|| format!("cannot load level {level}"))?;
    input::warn(&loaded.warnings);
    Ok(loaded.model)
}

/// Why the scene's own transfer function fixes the colours, or `None` where they follow the
/// field's range.
fn fixed_range(scene: &Scene) -> Option<String> {
    match scene.transfer_function.parts()? {
        (_, TfDomain::Field, _) => {
            Some("fixed by the scene's transfer-function points in field units".to_string())
        }
        (_, TfDomain::Normalized, Some(_)) => {
            Some("fixed by the scene's transfer_function.range".to_string())
        }
        (_, TfDomain::Normalized, None) => None,
    }
}

/// Sets the scene's transfer-function range to the union of the field ranges of `levels`
/// (reading each level but the one already loaded); returns the note saying so.
fn union_range(scene: &mut Scene, levels: &[usize], loaded: (usize, &Model)) -> Result<String> {
    let bar = output::progress_bar("colour range over the levels");
    let union = scene
        .resolved_model()
        .levels_range(levels, Some(loaded), &mut |done, of| {
            bar.set_position((1000 * done / of) as u64)
        });
    bar.finish_and_clear();
    let Some((lo, hi)) = union.context("reading the levels' colour range")? else {
        return Ok("the model's (no level has a field)".to_string());
    };
    match &mut scene.transfer_function {
        TransferFunctionSpec::Preset { range, .. } | TransferFunctionSpec::Points { range, .. } => {
            *range = Some([lo, hi]);
        }
    }
    Ok("the union of the levels' field ranges".to_string())
}

/// The transfer function's domain a frame of `model` gets.
fn frame_range(scene: &Scene, model: &Model) -> Result<(f64, f64)> {
    Ok(RenderParams::from_scene(scene, model, [1, 1])?
        .transfer_function
        .domain())
}

impl Frames {
    /// Renders `scene` (its camera, at the frames' size) and writes the next frame.
    fn render(
        &mut self,
        renderer: &mut Renderer,
        scene: &Scene,
        model: &Model,
        step: Step,
    ) -> Result<()> {
        let start = std::time::Instant::now();
        let params = RenderParams::from_scene(scene, model, self.size)?;
        let mut bars = StageBars::default();
        let rendered = renderer.render_with_progress(&params, &mut |s, f| bars.set(s, f))?;
        bars.finish();
        let frame = &rendered.frame;
        let [w, h] = self.size;
        let image = isovox_eval::RgbaImage {
            width: w,
            height: h,
            data: frame.rgba.clone(),
        };
        let index = self.lines.len();
        let name = format!("frame_{index:04}.png");
        let path = self.dir.join(&name);
        if self.legend {
            let tf = &params.transfer_function;
            output::write_png_with_legend(&image, model, tf, params.background, &path)?;
        } else {
            image.write_png(&path)?;
        }
        let (label, value) = match step {
            Step::Level(l) => (format!("level {l}"), l.to_string()),
            Step::Degrees(d) => (format!("{d:.1} degrees"), format!("{d}")),
        };
        self.lines.push(format!("{name} {index} {value}\n"));
        println!(
            "frame {}/{}: {label} -> {} ({:.2} s)",
            index + 1,
            self.total,
            path.display(),
            start.elapsed().as_secs_f64()
        );
        let non_finite = image.non_finite_count();
        if frame.truncated_pixels > 0 || non_finite > 0 {
            eprintln!(
                "warning: {name}: {} pixels cut short by the driver's loop limit, {non_finite} non-finite",
                frame.truncated_pixels
            );
        }
        Ok(())
    }
}

/// "1 frame", "2 frames".
fn count(n: usize) -> String {
    format!("{n} frame{}", if n == 1 { "" } else { "s" })
}

/// The `ffmpeg` command that joins the frames in `dir` into `dir/animation.mp4` (H.264, sizes
/// padded to even numbers as yuv420p needs).
fn ffmpeg_line(dir: &Path, fps: u32) -> String {
    let quote = |p: PathBuf| format!("'{}'", p.display().to_string().replace('\'', r"'\''"));
    format!(
        "ffmpeg -framerate {fps} -i {} -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' -c:v libx264 -pix_fmt yuv420p {}",
        quote(dir.join("frame_%04d.png")),
        quote(dir.join("animation.mp4"))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_ranges_parse() {
        let r = |first, last| Ok(LevelRange { first, last });
        assert_eq!(parse_levels("0..1"), r(Some(0), Some(1)));
        assert_eq!(parse_levels("2..=5"), r(Some(2), Some(5)));
        assert_eq!(parse_levels("3.."), r(Some(3), None));
        assert_eq!(parse_levels("..4"), r(None, Some(4)));
        assert_eq!(parse_levels(".."), r(None, None));
        assert_eq!(parse_levels("7"), r(Some(7), Some(7)));
        assert!(parse_levels("5..2").is_err_and(|e| e.contains("comes before")));
        assert!(parse_levels("a..2").is_err_and(|e| e.contains("'a' is not a level")));
        assert!(parse_levels("-1").is_err());
    }

    #[test]
    fn levels_are_chosen_among_the_fields_levels() {
        let all = [0, 2, 4, 6];
        let p = Path::new("r.hdf5");
        let range = |first, last| Some(LevelRange { first, last });
        let chosen = |r| choose_levels(r, &all, p, "s").map_err(|e| e.to_string());
        assert_eq!(chosen(None), Ok(vec![0, 2, 4, 6]));
        assert_eq!(chosen(range(Some(2), Some(4))), Ok(vec![2, 4]));
        assert_eq!(chosen(range(Some(4), None)), Ok(vec![4, 6]));
        assert_eq!(
            chosen(range(Some(1), Some(4))),
            Err("r.hdf5: --levels: field 's' has no level 1; its levels are 0, 2, 4, 6".into())
        );
    }
}
