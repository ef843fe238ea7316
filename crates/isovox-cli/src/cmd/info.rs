//! `isovox info`: what a model holds (blocks, degrees, control points, domains, bounding box,
//! field range) and its multi-block topology found from the geometry (interfaces, boundary and
//! degenerate faces, conforming components, non-conforming contacts), with, for a file that
//! states its topology (G+Smo's `<MultiPatch>`), whether the two agree. For an IFEM result,
//! the vector fields that `--displacement` takes; with `--displacement`, the deformed shape's
//! bounding box beside the undeformed one.

use crate::args::FieldArgs;
use crate::input;
use anyhow::{Context, Result};
use isovox_core::Model;
use isovox_core::topology::{StatedTopology, Topology};
use std::fmt::Write as _;

#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// A model file (`.g2`, G+Smo `.xml`, IFEM `.hdf5`), a scene (`.toml`) or `builtin:NAME`.
    pub input: String,
    #[command(flatten)]
    pub field: FieldArgs,
}

pub fn run(args: &InfoArgs) -> Result<()> {
    let input = &args.input;
    let loaded =
        input::load_full(input, &args.field).with_context(|| format!("cannot load {input}"))?;
    input::warn(&loaded.warnings);
    let mut s = describe(input, &loaded.model);
    describe_displacement(&mut s, input, &args.field, &loaded.model)?;
    describe_topology(&mut s, &loaded.model, loaded.stated_topology.as_ref());
    describe_index(&mut s, &loaded.model);
    print!("{s}");
    Ok(())
}

/// The vector fields of an IFEM result and, with `--displacement`, the deformed shape's
/// bounding box, the undeformed one's and the largest displacement.
fn describe_displacement(
    s: &mut String,
    input: &str,
    field: &FieldArgs,
    model: &Model,
) -> Result<()> {
    let path = std::path::Path::new(input);
    let is_ifem = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("hdf5") || e.eq_ignore_ascii_case("h5"));
    if is_ifem {
        let vectors: Vec<String> = isovox_core::formats::ifem::list_fields(path)?
            .iter()
            .filter(|f| f.components == 3)
            .map(|f| f.to_string())
            .collect();
        let _ = writeln!(
            s,
            "  vector fields (--field or --displacement NAME, or three scalar fields X,Y,Z): {}",
            if vectors.is_empty() {
                "none".to_string()
            } else {
                vectors.join(", ")
            }
        );
    }
    let Some(d) = input::displacement(field)? else {
        return Ok(());
    };
    let undeformed = FieldArgs {
        displacement: None,
        displacement_scale: None,
        ..field.clone()
    };
    let before = if input.ends_with(".toml") {
        let mut scene = isovox_core::scene::Scene::load(input)?;
        if let isovox_core::scene::ModelSource::File { displacement, .. } = &mut scene.model {
            *displacement = None;
        }
        scene.load_model()?.model.bbox()
    } else {
        input::load(input, &undeformed)?.0.bbox()
    };
    let largest = if is_ifem {
        let (u, _) = isovox_core::formats::ifem::read_displacement(path, &d.fields, field.level)?;
        let u: Vec<_> = u.into_iter().map(|p| p.1).collect();
        format!(
            ", largest |u| {:.6e}",
            isovox_core::deform::max_magnitude(&u)
        )
    } else {
        String::new()
    };
    let after = model.bbox();
    let _ = writeln!(
        s,
        "  displaced by {} at scale {}: bounding box {} (undeformed {}){largest}",
        d.fields,
        d.scale,
        box_text(&after),
        box_text(&before)
    );
    Ok(())
}

/// `[x0, x1] x [y0, y1] x [z0, z1]`.
fn box_text(b: &isovox_core::Aabb) -> String {
    format!(
        "[{:.6}, {:.6}] x [{:.6}, {:.6}] x [{:.6}, {:.6}]",
        b.min.x, b.max.x, b.min.y, b.max.y, b.min.z, b.max.z
    )
}

/// The spatial index lines: the hierarchies over the boundary faces' sub-patches (pass 1) and
/// over the blocks (point location), their size and build time.
fn describe_index(s: &mut String, model: &Model) {
    let t = std::time::Instant::now();
    let patches = isovox_core::intersect::PatchSet::boundary(model, &Default::default());
    let faces_s = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let locator = isovox_core::model::Locator::new(model);
    let blocks_s = t.elapsed().as_secs_f64();
    let line = |what: &str, bvh: Option<&isovox_core::bvh::Bvh>, seconds: f64| match bvh {
        Some(b) => {
            let st = b.stats();
            format!(
                "  spatial index, {what}: {} item(s), {} node(s), {} leaves, depth {}, {:.1} KB ({:.2} s to build)",
                st.items,
                st.nodes,
                st.leaves,
                st.depth,
                st.bytes as f64 / 1e3,
                seconds
            )
        }
        None => format!("  spatial index, {what}: none (every item is tested)"),
    };
    let _ = writeln!(
        s,
        "{}",
        line(
            "boundary sub-patches (with building them)",
            patches.index.boundary.as_ref(),
            faces_s
        )
    );
    let _ = writeln!(
        s,
        "{}",
        line("blocks (with their seed grids)", locator.index(), blocks_s)
    );
}

/// The topology lines of the report.
fn describe_topology(s: &mut String, model: &Model, stated: Option<&StatedTopology>) {
    let topo = Topology::find(model);
    let _ = writeln!(
        s,
        "  topology: {} block(s), {} interface(s), {} boundary face(s), {} degenerate face(s), {} component(s), {} non-conforming contact(s)",
        model.blocks.len(),
        topo.interfaces.len(),
        topo.boundary_faces(),
        topo.degenerate_faces(),
        topo.components(),
        topo.contacts.len()
    );
    let jumps = topo
        .interfaces
        .iter()
        .filter(|f| !f.field_continuous)
        .count();
    if jumps > 0 {
        let _ = writeln!(
            s,
            "    the shown field jumps across {jumps} of the interfaces: they stay boundaries of both blocks for the ray-caster"
        );
    }
    for c in &topo.contacts {
        let _ = writeln!(
            s,
            "    contact: block {} {} touches block {} {} without a conforming map",
            c.a.block,
            c.a.face.name(),
            c.b.block,
            c.b.face.name()
        );
    }
    let Some(stated) = stated else {
        return;
    };
    let mismatches = topo.check_stated(model, stated);
    let _ = writeln!(
        s,
        "  stated topology (line {}): {} interface(s), {} boundary face(s): {}",
        stated.line,
        stated.interfaces.len(),
        stated.boundary.len(),
        if mismatches.is_empty() {
            "agrees with the geometry".to_string()
        } else {
            format!("{} disagreement(s) with the geometry", mismatches.len())
        }
    );
    for m in &mismatches {
        let _ = writeln!(s, "    {m}");
    }
}

/// The `info` report.
fn describe(input: &str, model: &Model) -> String {
    let mut s = String::new();
    let bb = model.bbox();
    let _ = writeln!(
        s,
        "{input}: {} block(s), {} control points",
        model.blocks.len(),
        model.num_control_points()
    );
    let _ = writeln!(
        s,
        "  bounding box [{:.6}, {:.6}] x [{:.6}, {:.6}] x [{:.6}, {:.6}] (diagonal {:.6})",
        bb.min.x,
        bb.max.x,
        bb.min.y,
        bb.max.y,
        bb.min.z,
        bb.max.z,
        bb.diagonal()
    );
    if let Some(d) = &model.derived {
        let (lo, hi) = d.range;
        let _ = writeln!(
            s,
            "  shown: {} ({}), range [{lo:.6e}, {hi:.6e}] (sampled at 5 points per element and direction)",
            d.field.label(model),
            d.field.name()
        );
    }
    match (model.field_name.as_deref(), model.has_field()) {
        (name, true) => {
            let (lo, hi) = model
                .blocks
                .iter()
                .filter_map(|b| b.field_range)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, b| {
                    (a.0.min(b.0), a.1.max(b.1))
                });
            let _ = writeln!(
                s,
                "  field '{}': range [{lo:.6e}, {hi:.6e}]",
                name.unwrap_or("field")
            );
        }
        _ => match &model.vector_name {
            Some(v) => {
                let _ = writeln!(s, "  field: the vector field '{v}' (3 components)");
            }
            None => {
                let _ = writeln!(s, "  field: none");
            }
        },
    }
    for (i, b) in model.blocks.iter().enumerate() {
        describe_block(&mut s, i, b);
    }
    s
}

/// One block's lines of the report.
fn describe_block(s: &mut String, i: usize, b: &isovox_core::Block) {
    let g = &b.geometry;
    let deg = g.orders().map(|o| o - 1);
    let n = g.n_ctrl();
    let dom = g.domain();
    let elems = g.knots().each_ref().map(|k| k.elements().len());
    let bb = g.bbox();
    let _ = writeln!(
        s,
        "  block {i} '{}': degrees {}x{}x{}, control points {}x{}x{} = {}, elements {}x{}x{}{}",
        b.name,
        deg[0],
        deg[1],
        deg[2],
        n[0],
        n[1],
        n[2],
        g.num_ctrl(),
        elems[0],
        elems[1],
        elems[2],
        if g.is_rational() { ", rational" } else { "" }
    );
    let _ = writeln!(
        s,
        "    domain [{}, {}] x [{}, {}] x [{}, {}]; bbox [{:.6}, {:.6}] x [{:.6}, {:.6}] x [{:.6}, {:.6}]",
        dom[0].0,
        dom[0].1,
        dom[1].0,
        dom[1].1,
        dom[2].0,
        dom[2].1,
        bb.min.x,
        bb.max.x,
        bb.min.y,
        bb.max.y,
        bb.min.z,
        bb.max.z
    );
    if let (Some(f), Some((lo, hi))) = (&b.field, b.field_range) {
        let fd = f.orders().map(|o| o - 1);
        let fnc = f.n_ctrl();
        let _ = writeln!(
            s,
            "    field: degrees {}x{}x{}, control points {}x{}x{}, range [{lo:.6e}, {hi:.6e}]",
            fd[0], fd[1], fd[2], fnc[0], fnc[1], fnc[2]
        );
    }
    if let Some(v) = &b.vector {
        let (vd, vn) = (v.orders().map(|o| o - 1), v.n_ctrl());
        let _ = writeln!(
            s,
            "    vector field: degrees {}x{}x{}, control points {}x{}x{}",
            vd[0], vd[1], vd[2], vn[0], vn[1], vn[2]
        );
    }
}
