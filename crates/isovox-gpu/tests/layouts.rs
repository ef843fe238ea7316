//! CPU-only: the structs and constants Rust shares with WGSL agree, as naga lays out and
//! evaluates the composed shaders. Every struct of the same name as a Rust GPU struct
//! ([`isovox_gpu::raycast::shared_layouts`]) has the same members, in order, at the same byte
//! offsets, and the same size; every `const` of every shader is either one with a Rust value
//! ([`isovox_gpu::shader::shared_constants`]), with that value, or one of the shader's own
//! ([`WGSL_ONLY`]).
#![allow(clippy::unwrap_used)]

use isovox_gpu::shader::{MODULES, SharedValue, compose, shared_constants};

/// WGSL constants with no Rust counterpart: the shaders' own limits and flags, and the f32
/// versions of CPU tolerances that differ from the f64 ones.
const WGSL_ONLY: &[&str] = &[
    // intersect.wgsl: the per-pixel hit list and candidate batch.
    "MAX_HITS",
    "CANDIDATES",
    // intersect.rs `BORDER_EPS` is 1e-9 in f64; f32 needs 1e-6.
    "BORDER_EPS",
    // inversion.rs `SINGULAR_RATIO` scaled for f32.
    "SINGULAR_RATIO",
    // march.wgsl's flags in `MarchState::flags`, written and read by the device only.
    "MS_CAPPED",
    "MS_DONE",
    "MS_AFTER_GRID",
    "MS_LEVEL_SHIFT",
    // surfaces.wgsl's kinds of `Step` (an enum in surfaces.rs).
    "STEP_VOLUME",
    "STEP_SURFACE",
    "STEP_PROBE",
];

fn parse(name: &str) -> (String, naga::Module) {
    let src = compose(name).unwrap_or_else(|e| panic!("{name}: {e}"));
    let module = naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
    (src, module)
}

#[test]
fn shared_structs_have_the_rust_layouts() {
    let rust = isovox_gpu::raycast::shared_layouts();
    let mut found = std::collections::HashSet::new();
    let mut errors = Vec::new();
    for (name, _) in MODULES {
        let (_, module) = parse(name);
        for (_, ty) in module.types.iter() {
            let (Some(ty_name), naga::TypeInner::Struct { members, span }) = (&ty.name, &ty.inner)
            else {
                continue;
            };
            let Some(layout) = rust.iter().find(|l| l.wgsl_name == ty_name) else {
                continue;
            };
            found.insert(layout.wgsl_name);
            let wgsl: Vec<(&str, usize)> = members
                .iter()
                .map(|m| (m.name.as_deref().unwrap_or("?"), m.offset as usize))
                .collect();
            if wgsl != layout.members {
                errors.push(format!(
                    "{name}: struct {ty_name}: members (name, offset)\n  WGSL {wgsl:?}\n  Rust {:?}",
                    layout.members
                ));
            }
            if *span as usize != layout.size {
                errors.push(format!(
                    "{name}: struct {ty_name}: size WGSL {span}, Rust {}",
                    layout.size
                ));
            }
        }
    }
    for l in &rust {
        if !found.contains(l.wgsl_name) {
            errors.push(format!("no shader declares struct {}", l.wgsl_name));
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}

/// The value of a constant whose initialiser naga evaluated to a literal.
fn literal(module: &naga::Module, c: &naga::Constant) -> Option<SharedValue> {
    match module.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => Some(SharedValue::U32(v)),
        naga::Expression::Literal(naga::Literal::F32(v)) => Some(SharedValue::F32(v)),
        _ => None,
    }
}

#[test]
fn shared_constants_have_the_rust_values() {
    let rust = shared_constants();
    let mut found = std::collections::HashSet::new();
    let mut errors = Vec::new();
    for (name, _) in MODULES {
        let (_, module) = parse(name);
        for (_, c) in module.constants.iter() {
            let Some(c_name) = c.name.as_deref() else {
                continue;
            };
            let value = literal(&module, c);
            match rust.iter().find(|(n, _)| *n == c_name) {
                Some((n, v)) => {
                    found.insert(*n);
                    if value != Some(*v) {
                        errors.push(format!(
                            "{name}: const {c_name}: WGSL {value:?}, Rust {v:?}"
                        ));
                    }
                }
                None if WGSL_ONLY.contains(&c_name) => {}
                None => errors.push(format!(
                    "{name}: const {c_name} ({value:?}) is neither shared with Rust nor listed \
                     as the shaders' own"
                )),
            }
        }
    }
    for (n, _) in &rust {
        if !found.contains(n) {
            errors.push(format!("no shader declares const {n}"));
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}
