//! WGSL sources and their composition.
//!
//! The shaders live in `shaders/` at the workspace root. A line `//#import NAME` pulls in the
//! module `NAME` (depth first); each module is included once per composed shader, so shared
//! modules (`model`, `spline`) are written and imported once. A CPU-only test composes and
//! validates every shader with naga.

/// Every WGSL module: (name, source).
pub const MODULES: &[(&str, &str)] = &[
    ("model", include_str!("../../../shaders/model.wgsl")),
    ("spline", include_str!("../../../shaders/spline.wgsl")),
    ("faces", include_str!("../../../shaders/faces.wgsl")),
    ("eval", include_str!("../../../shaders/eval.wgsl")),
    ("voxelize", include_str!("../../../shaders/voxelize.wgsl")),
    ("mip", include_str!("../../../shaders/mip.wgsl")),
    (
        "grid_probe",
        include_str!("../../../shaders/grid_probe.wgsl"),
    ),
    ("raycast", include_str!("../../../shaders/raycast.wgsl")),
];

/// A shader composition error (a missing module or an import cycle).
#[derive(Debug, thiserror::Error)]
pub enum ShaderError {
    #[error("WGSL module '{0}' not found (imported from '{1}')")]
    Missing(String, String),
    #[error("WGSL import cycle through '{0}'")]
    Cycle(String),
}

fn source(name: &str) -> Option<&'static str> {
    MODULES.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

/// Composes module `name` with its imports into one WGSL source.
pub fn compose(name: &str) -> Result<String, ShaderError> {
    let mut out = String::new();
    let mut done = Vec::new();
    let mut stack = Vec::new();
    include(name, "<root>", &mut out, &mut done, &mut stack)?;
    Ok(out)
}

fn include<'a>(
    name: &'a str,
    from: &str,
    out: &mut String,
    done: &mut Vec<&'a str>,
    stack: &mut Vec<&'a str>,
) -> Result<(), ShaderError> {
    if done.contains(&name) {
        return Ok(());
    }
    if stack.contains(&name) {
        return Err(ShaderError::Cycle(name.to_string()));
    }
    let src =
        source(name).ok_or_else(|| ShaderError::Missing(name.to_string(), from.to_string()))?;
    stack.push(name);
    for line in src.lines() {
        if let Some(dep) = line.trim().strip_prefix("//#import ") {
            let dep = MODULES.iter().map(|(n, _)| *n).find(|n| *n == dep.trim());
            match dep {
                Some(d) => include(d, name, out, done, stack)?,
                None => {
                    return Err(ShaderError::Missing(
                        line.trim()[10..].trim().to_string(),
                        name.to_string(),
                    ));
                }
            }
        }
    }
    stack.pop();
    out.push_str(&format!("// ---- module {name} ----\n"));
    out.push_str(src);
    out.push('\n');
    done.push(name);
    Ok(())
}
