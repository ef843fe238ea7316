//! Every real file in `../shared/data` loads with the right structure and values, and the writers
//! round-trip. See `../shared/data/SOURCES.md` for where the files come from and what they hold.
#![allow(clippy::unwrap_used)]

mod common;

use common::data_dir;

use isovox_core::formats::g2::{read_g2, read_g2_file, write_g2, write_volumes};
use isovox_core::formats::gismo::{read_gismo, write_gismo};
use isovox_core::formats::ifem::{list_fields, read_ifem, read_ifem_with_warnings};
use isovox_core::formats::{LoadOptions, load_model};
use isovox_core::{Model, SplineVolume};
use std::path::{Path, PathBuf};

/// A small deterministic generator (xorshift64*), so "random" points are reproducible.
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn param(&mut self, v: &SplineVolume) -> [f64; 3] {
        let d = v.domain();
        [0, 1, 2].map(|i| d[i].0 + (d[i].1 - d[i].0) * self.next_f64())
    }
}

fn g2(dir: &Path, name: &str) -> Vec<SplineVolume> {
    let f = read_g2_file(&dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
    assert!(f.warnings.is_empty(), "{name}: {:?}", f.warnings);
    f.volumes.into_iter().map(|v| v.volume).collect()
}

fn load(path: &Path) -> Model {
    load_model(path, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .model
}

#[test]
fn backstep_4() {
    let Some(dir) = data_dir() else { return };
    let vols = g2(&dir, "ifem__backstep-4.g2");
    assert_eq!(vols.len(), 4);
    for v in &vols {
        assert_eq!(v.orders(), [2, 2, 2]);
        assert_eq!(v.dim(), 3);
        assert!(!v.is_rational());
    }
    assert_eq!(vols.iter().map(SplineVolume::num_ctrl).sum::<usize>(), 32);
    let m = load(&dir.join("ifem__backstep-4.g2"));
    assert_eq!(m.blocks.len(), 4);
    assert_eq!(m.blocks[2].name, "block 2");
    assert!(!m.has_field());
    let b = m.bbox();
    assert_eq!(
        (b.min.to_array(), b.max.to_array()),
        ([0.0, 0.0, -1.0], [3.0, 1.0, 1.0])
    );
}

#[test]
fn uneven_3d() {
    let Some(dir) = data_dir() else { return };
    let vols = g2(&dir, "ifem__3d_uneven.g2");
    assert_eq!(vols.len(), 2);
    assert_eq!(vols[0].orders(), [3, 3, 3]);
    assert_eq!(vols[1].orders(), [3, 3, 3]);
    assert_eq!(vols[0].n_ctrl(), [3, 3, 6]);
    assert_eq!(vols[1].n_ctrl(), [6, 3, 4]);
    assert_eq!(vols.iter().map(SplineVolume::num_ctrl).sum::<usize>(), 126);
    let c = vols[0].control_point(0);
    assert!((c.x - 41.635010).abs() < 1e-12 && (c.y + 90.713995).abs() < 1e-12);
}

#[test]
fn annulus_is_an_exact_rational_half_annulus() {
    let Some(dir) = data_dir() else { return };
    let vols = g2(&dir, "ifem-elasticity__annulus3D.g2");
    assert_eq!(vols.len(), 1);
    let v = &vols[0];
    assert!(v.is_rational());
    assert_eq!(v.orders(), [3, 2, 2]);
    assert_eq!(v.n_ctrl(), [5, 2, 2]);
    let d = v.domain();
    assert_eq!(d[0].0, 0.0);
    assert!((d[0].1 - std::f64::consts::PI).abs() < 1e-12, "{:?}", d[0]);
    let w = v.weights().expect("weights");
    let lo = std::f64::consts::FRAC_1_SQRT_2 - 1e-12;
    assert!(w.iter().all(|&w| (lo..=1.0).contains(&w)), "{w:?}");
    let mut rng = Rng(0x5eed);
    for _ in 0..200 {
        let uvw = rng.param(v);
        let p = v.point(uvw);
        let r = p.x.hypot(p.y);
        assert!(
            (5.0 - 1e-12..=7.0 + 1e-12).contains(&r),
            "r = {r} at {uvw:?}"
        );
        assert!(
            (-1e-12..=1.0 + 1e-12).contains(&p.z),
            "z = {} at {uvw:?}",
            p.z
        );
        // The inner face (v = vmin) is the circle of radius 5, exactly.
        let q = v.point([uvw[0], d[1].0, uvw[2]]);
        assert!(
            (q.x.hypot(q.y) - 5.0).abs() < 1e-12,
            "inner r = {} at u = {}",
            q.x.hypot(q.y),
            uvw[0]
        );
        let q = v.point([uvw[0], d[1].1, uvw[2]]);
        assert!(
            (q.x.hypot(q.y) - 7.0).abs() < 1e-12,
            "outer r = {}",
            q.x.hypot(q.y)
        );
    }
}

#[test]
fn cylinder() {
    let Some(dir) = data_dir() else { return };
    let vols = g2(&dir, "ifem-elasticity__cylinder.g2");
    assert_eq!(vols.len(), 1);
    let v = &vols[0];
    assert_eq!(v.orders(), [5, 5, 2]);
    assert_eq!(v.n_ctrl(), [21, 10, 3]);
    assert_eq!(v.num_ctrl(), 630);
    assert_eq!(v.domain()[0], (0.0, 4.0));
    // Closed: the first and last control point rows in u coincide.
    for k in 0..3 {
        for j in 0..10 {
            let a = v.control_point(v.index(0, j, k));
            let b = v.control_point(v.index(20, j, k));
            assert!(a.distance(b) < 1e-12, "{a} {b}");
        }
    }
}

#[test]
fn two_vols_keeps_aux_data() {
    let Some(dir) = data_dir() else { return };
    let f = read_g2_file(&dir.join("gotools-data__two_vols.g2")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(f.volumes.len(), 2);
    assert_eq!(f.volumes[0].aux, vec![0, 255, 0, 255]);
    assert_eq!(f.volumes[1].aux, vec![0, 0, 255, 255]);
    assert_eq!(f.volumes[0].line, 1);
    for v in &f.volumes {
        assert_eq!(v.volume.orders(), [2, 2, 2]);
    }
    // write_g2 keeps the aux data.
    let again =
        read_g2(&write_g2(&f.volumes), Path::new("again.g2")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(again.volumes[1].aux, vec![0, 0, 255, 255]);
}

#[test]
fn vols_cross() {
    let Some(dir) = data_dir() else { return };
    let vols = g2(&dir, "gotools-data__vols.g2");
    assert_eq!(vols.len(), 6);
    assert_eq!(vols.iter().map(SplineVolume::num_ctrl).sum::<usize>(), 48);
    let m = load(&dir.join("gotools-data__vols.g2"));
    let b = m.bbox();
    assert_eq!(
        (b.min.to_array(), b.max.to_array()),
        ([0.0, 0.0, 0.0], [3.0, 3.0, 2.0])
    );
}

fn bits(v: &SplineVolume) -> Vec<u64> {
    // -0.0 and 0.0 are the same number; the writer prints both as "0".
    let norm = |x: f64| if x == 0.0 { 0 } else { x.to_bits() };
    let mut out: Vec<u64> = v
        .knots()
        .iter()
        .flat_map(|k| k.knots().iter().map(|&x| norm(x)))
        .collect();
    out.extend(v.coefs().iter().map(|&x| norm(x)));
    out.extend(v.weights().unwrap_or(&[]).iter().map(|&x| norm(x)));
    out
}

fn g2_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("data dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "g2"))
        .collect();
    v.sort();
    v
}

#[test]
fn g2_write_read_round_trip_is_bit_exact() {
    let Some(dir) = data_dir() else { return };
    let files = g2_files(&dir);
    assert_eq!(files.len(), 6, "{files:?}");
    for p in files {
        let a = read_g2_file(&p).unwrap_or_else(|e| panic!("{e}"));
        let text = write_g2(&a.volumes);
        let b =
            read_g2(&text, Path::new("rt.g2")).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(a.volumes.len(), b.volumes.len());
        for (x, y) in a.volumes.iter().zip(&b.volumes) {
            assert_eq!(x.volume.n_ctrl(), y.volume.n_ctrl());
            assert_eq!(x.aux, y.aux);
            assert!(
                bits(&x.volume) == bits(&y.volume),
                "{}: round trip differs",
                p.display()
            );
        }
        // And once more: the written text is a fixed point.
        assert_eq!(write_g2(&b.volumes), text, "{}", p.display());
        let plain = write_volumes(a.volumes.iter().map(|v| &v.volume));
        assert_eq!(
            read_g2(&plain, Path::new("p.g2"))
                .map(|f| f.volumes.len())
                .ok(),
            Some(a.volumes.len())
        );
    }
}

#[test]
fn gismo_write_read_round_trip() {
    let Some(dir) = data_dir() else { return };
    for p in g2_files(&dir) {
        let vols: Vec<SplineVolume> = read_g2_file(&p)
            .unwrap_or_else(|e| panic!("{e}"))
            .volumes
            .into_iter()
            .map(|v| v.volume)
            .collect();
        let xml = write_gismo(&vols);
        let back = read_gismo(&xml, Path::new("rt.xml"))
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(back.len(), vols.len());
        for (a, b) in vols.iter().zip(&back) {
            assert_eq!(a.is_rational(), b.is_rational());
            assert!(
                bits(a) == bits(b),
                "{}: XML round trip differs",
                p.display()
            );
        }
    }
}

#[test]
fn gismo_reads_the_g_smo_layout() {
    // Written the way G+Smo writes it (format="ASCII", index attributes, a 2D geometry to skip,
    // a NURBS volume with Euclidean coefficients and a field volume with geoDim 1).
    let mut coefs = String::new();
    for k in 0..3 {
        for j in 0..2 {
            for i in 0..2 {
                coefs.push_str(&format!("{i}.0 {j}.0 {}\n", k as f64 * 0.5));
            }
        }
    }
    let kv = |d: usize, p: usize, knots: &str| {
        format!(
            "<Basis type=\"BSplineBasis\" index=\"{d}\"><KnotVector degree=\"{p}\" format=\"ASCII\">{knots}</KnotVector></Basis>"
        )
    };
    let basis = format!(
        "{}{}{}",
        kv(0, 1, "0 0 1 1"),
        kv(1, 1, "0 0 1 1"),
        kv(2, 2, "0 0 0 1 1 1")
    );
    let xml = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<xml>
  <Geometry type="TensorBSpline2" id="7"><Basis type="TensorBSplineBasis2"/></Geometry>
  <Geometry type="TensorBSpline3" id="100">
    <Basis type="TensorBSplineBasis3">{basis}</Basis>
    <coefs geoDim="3" format="ASCII">{coefs}</coefs>
  </Geometry>
  <Geometry type="TensorNurbs3" id="101">
    <Basis type="TensorNurbsBasis3">
      <Basis type="TensorBSplineBasis3">{basis}</Basis>
      <weights>1 1 1 1 0.5 0.5 0.5 0.5 1 1 1 1</weights>
    </Basis>
    <coefs geoDim="3">{coefs}</coefs>
  </Geometry>
  <Geometry type="TensorBSpline3" id="102">
    <Basis type="TensorBSplineBasis3">{basis}</Basis>
    <coefs geoDim="1">0 1 2 3 4 5 6 7 8 9 10 11</coefs>
  </Geometry>
</xml>"#
    );
    let f = isovox_core::formats::gismo::read_gismo_full(&xml, Path::new("g.xml"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(f.volumes.len(), 3);
    assert_eq!(f.warnings.len(), 1, "{:?}", f.warnings);
    assert!(f.warnings[0].contains("TensorBSpline2"));
    assert_eq!(f.volumes[0].geometry_index, 1);
    assert_eq!(f.volumes[0].id.as_deref(), Some("100"));
    let (a, b, s) = (
        &f.volumes[0].volume,
        &f.volumes[1].volume,
        &f.volumes[2].volume,
    );
    assert_eq!(a.orders(), [2, 2, 3]);
    assert_eq!(a.n_ctrl(), [2, 2, 3]);
    assert!(b.is_rational() && !a.is_rational());
    // Euclidean coefficients: the same control points, the weights only change the interior.
    assert_eq!(a.control_point(5), b.control_point(5));
    assert_eq!(b.weight(5), 0.5);
    let pa = a.point([0.3, 0.6, 0.5]);
    let pb = b.point([0.3, 0.6, 0.5]);
    assert!((pa.x - 0.3).abs() < 1e-14 && (pb.x - 0.3).abs() < 1e-14 && (pa.z - 0.5).abs() < 1e-14);
    assert_eq!(b.point([0.3, 0.6, 0.0]).z, 0.0);
    assert_eq!(s.dim(), 1);
    // And as a model, the scalar volume is paired with the first geometry.
    let dir = std::env::temp_dir().join(format!("isovox-formats-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let path = dir.join("g.xml");
    std::fs::write(&path, &xml).expect("write");
    let loaded = load_model(&path, &LoadOptions::default());
    let _ = std::fs::remove_dir_all(&dir);
    let loaded = loaded.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(loaded.model.blocks.len(), 2);
    // 2 geometries, 1 scalar volume: not pairable, so no field, and a warning says so.
    assert!(!loaded.model.has_field());
    assert!(
        loaded
            .warnings
            .iter()
            .any(|w| w.contains("without a field")),
        "{:?}",
        loaded.warnings
    );
}

#[test]
fn g2_field_file_gives_a_field() {
    let Some(dir) = data_dir() else { return };
    // A field on backstep-4: f = x on each block (the blocks are trilinear, so f = first
    // coordinate of the control points, a dim-1 volume on the same knots).
    let geo = dir.join("ifem__backstep-4.g2");
    let vols = g2(&dir, "ifem__backstep-4.g2");
    let fields: Vec<SplineVolume> = vols
        .iter()
        .map(|v| {
            let c: Vec<f64> = (0..v.num_ctrl()).map(|i| v.control_point(i).x).collect();
            SplineVolume::new(v.knots().clone(), 1, c, None).expect("field")
        })
        .collect();
    let tmp = std::env::temp_dir().join(format!("isovox-field-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).expect("tmp");
    let fp = tmp.join("temperature.g2");
    std::fs::write(&fp, write_volumes(&fields)).expect("write");
    let short = tmp.join("short.g2");
    std::fs::write(&short, write_volumes(&fields[..3])).expect("write");
    let opts = LoadOptions {
        field_path: Some(fp.clone()),
        ..Default::default()
    };
    let loaded = load_model(&geo, &opts);
    let bad = load_model(
        &geo,
        &LoadOptions {
            field_path: Some(short.clone()),
            ..Default::default()
        },
    );
    let wrong_dim = load_model(
        &geo,
        &LoadOptions {
            field_path: Some(geo.clone()),
            ..Default::default()
        },
    );
    let _ = std::fs::remove_dir_all(&tmp);
    let m = loaded.unwrap_or_else(|e| panic!("{e}")).model;
    assert_eq!(m.field_name.as_deref(), Some("temperature"));
    assert!(m.blocks.iter().all(|b| b.field.is_some()));
    let (lo, hi) = m.field_range().expect("range");
    assert_eq!((lo, hi), (0.0, 3.0));
    let e = bad.expect_err("3 fields for 4 blocks").to_string();
    assert!(
        e.contains("short.g2") && e.contains("ifem__backstep-4.g2") && e.contains("3 volume(s)"),
        "{e}"
    );
    let e = wrong_dim.expect_err("dim 3 field").to_string();
    assert!(e.contains("has dim 3, expected 1"), "{e}");
}

fn hdf5(dir: &Path) -> PathBuf {
    dir.join("ifem__Field3D-1P.hdf5")
}

#[test]
fn ifem_lists_fields() {
    let Some(dir) = data_dir() else { return };
    let fields = list_fields(&hdf5(&dir)).unwrap_or_else(|e| panic!("{e}"));
    let find = |n: &str| {
        fields
            .iter()
            .find(|f| f.name == n)
            .unwrap_or_else(|| panic!("no {n} in {fields:?}"))
    };
    let p = find("p");
    assert_eq!(
        (p.level, p.basis.as_str(), p.patches, p.components),
        (0, "Stokes-2", 1, 1)
    );
    let u = find("u");
    assert_eq!(
        (u.level, u.basis.as_str(), u.patches, u.components),
        (0, "Stokes-1", 1, 3)
    );
    let c = find("u_x,y");
    assert_eq!((c.basis.as_str(), c.components), ("Stokes-1", 1));
    assert_eq!(find("sigma_zz").components, 1);
    assert_eq!(find("p-rec").basis, "Stokes-1");
}

#[test]
fn ifem_pressure_is_x2y2z2() {
    let Some(dir) = data_dir() else { return };
    let m = read_ifem(&hdf5(&dir), "p", None, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.blocks.len(), 1);
    assert_eq!(m.field_name.as_deref(), Some("p"));
    let b = &m.blocks[0];
    assert_eq!(b.geometry.orders(), [4, 4, 4]);
    assert_eq!(b.geometry.n_ctrl(), [6, 6, 6]);
    let f = b.field.as_ref().expect("field");
    assert!((f.eval_scalar([0.5, 0.5, 0.5]) - 0.015625).abs() < 1e-12);
    let mut rng = Rng(42);
    for _ in 0..200 {
        let uvw = rng.param(&b.geometry);
        let x = b.geometry.point(uvw);
        // Identity geometry.
        assert!(
            (x - glam::DVec3::from(uvw)).length() < 1e-12,
            "{x} at {uvw:?}"
        );
        let want = (x.x * x.y * x.z).powi(2);
        let got = f.eval_scalar(uvw);
        assert!((got - want).abs() < 1e-12, "p({x}) = {got}, want {want}");
    }
}

#[test]
fn ifem_velocity_components() {
    // A field of 3 components is a vector field (ParaView's array), shown by its magnitude; one
    // component is NAME[k] or the reader's component index.
    let Some(dir) = data_dir() else { return };
    let (m, warnings) =
        read_ifem_with_warnings(&hdf5(&dir), "u", None, None).unwrap_or_else(|e| panic!("{e}"));
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(
        (m.field_name.as_deref(), m.vector_name.as_deref()),
        (None, Some("u"))
    );
    assert_eq!(m.blocks[0].geometry.n_ctrl(), [9, 9, 9]);
    let shown = isovox_core::derived::shown(m.clone(), None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        shown.derived.map(|d| d.field),
        Some(isovox_core::derived::DerivedField::Magnitude)
    );
    assert_eq!(shown.shown_name().as_deref(), Some("|u|"));
    let m0 = read_ifem(&hdf5(&dir), "u[0]", None, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m0.field_name.as_deref(), Some("u[0]"));
    let m1 = read_ifem(&hdf5(&dir), "u", Some(0), Some(1)).unwrap_or_else(|e| panic!("{e}"));
    let m2 = read_ifem(&hdf5(&dir), "u", None, Some(2)).unwrap_or_else(|e| panic!("{e}"));
    let mut rng = Rng(7);
    let vector = m.blocks[0].vector.as_ref().expect("vector field");
    for _ in 0..100 {
        let uvw = rng.param(&m.blocks[0].geometry);
        let [x, y, z] = uvw;
        let want = [
            x.powi(3) * y * y * z * z / 3.0,
            x * x * y.powi(3) * z * z / 3.0,
            -2.0 * x * x * y * y * z.powi(3) / 3.0,
        ];
        let got = vector.point(uvw).to_array();
        for (c, model) in [&m0, &m1, &m2].into_iter().enumerate() {
            let one = model.blocks[0]
                .field
                .as_ref()
                .expect("field")
                .eval_scalar(uvw);
            for (what, got) in [("u", got[c]), ("the component", one)] {
                assert!(
                    (got - want[c]).abs() < 1e-12,
                    "{what} [{c}]({uvw:?}) = {got}, want {}",
                    want[c]
                );
            }
        }
        let magnitude = want.iter().map(|w| w * w).sum::<f64>().sqrt();
        let got = isovox_core::voxel::shown_field(&shown, 0, uvw);
        assert!(
            (got - magnitude).abs() < 1e-12,
            "|u|({uvw:?}) = {got}, want {magnitude}"
        );
    }
    let e = read_ifem(&hdf5(&dir), "u", None, Some(3))
        .expect_err("no component 3")
        .to_string();
    assert!(
        e.contains("3 component(s); component 3 does not exist"),
        "{e}"
    );
}

#[test]
fn ifem_via_load_model() {
    let Some(dir) = data_dir() else { return };
    let opts = LoadOptions {
        field_name: Some("u_x,y".into()),
        ..Default::default()
    };
    let l = load_model(&hdf5(&dir), &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(l.model.blocks.len(), 1);
    assert_eq!(l.model.field_name.as_deref(), Some("u_x,y"));
    // Without a name the file's many fields make it ambiguous: the error lists them.
    let e = load_model(&hdf5(&dir), &LoadOptions::default())
        .expect_err("ambiguous")
        .to_string();
    assert!(
        e.contains("choose one by name") && e.contains("'p'") && e.contains("'u_x,y'"),
        "{e}"
    );
}

#[test]
fn every_data_file_loads_as_a_model() {
    let Some(dir) = data_dir() else { return };
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("dir") {
        let p = e.expect("entry").path();
        let opts = match p.extension().and_then(|e| e.to_str()) {
            Some("g2") => LoadOptions::default(),
            Some("hdf5") => LoadOptions {
                field_name: Some("p".into()),
                ..Default::default()
            },
            _ => continue,
        };
        let l = load_model(&p, &opts).unwrap_or_else(|e| panic!("{e}"));
        assert!(!l.model.blocks.is_empty());
        assert!(l.model.size() > 0.0);
        n += 1;
    }
    assert_eq!(n, 7);
    let e = load_model(Path::new("model.stl"), &LoadOptions::default())
        .expect_err("stl")
        .to_string();
    assert!(e.contains("unknown file type '.stl'"), "{e}");
}

#[test]
fn gismo_scalar_volume_pairs_with_the_geometry() {
    let kv = |hi: f64| isovox_core::KnotVector::new(vec![0.0, 0.0, hi, hi], 2).expect("kv");
    let knots = [kv(1.0), kv(1.0), kv(1.0)];
    let mut pts = Vec::new();
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                pts.extend([i as f64, j as f64, k as f64]);
            }
        }
    }
    let geo = SplineVolume::new(knots.clone(), 3, pts, None).expect("geo");
    let fld = SplineVolume::new(knots, 1, (0..8).map(f64::from).collect(), None).expect("field");
    let dir = std::env::temp_dir().join(format!("isovox-pair-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let path = dir.join("pair.xml");
    std::fs::write(&path, write_gismo([&geo, &fld])).expect("write");
    let loaded = load_model(
        &path,
        &LoadOptions {
            field_name: Some("rho".into()),
            ..Default::default()
        },
    );
    let _ = std::fs::remove_dir_all(&dir);
    let l = loaded.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(l.model.blocks.len(), 1);
    assert_eq!(l.model.field_name.as_deref(), Some("rho"));
    assert!(
        l.warnings.iter().any(|w| w.contains("paired")),
        "{:?}",
        l.warnings
    );
    assert_eq!(l.model.field_range(), Some((0.0, 7.0)));
}

#[test]
fn ifem_later_level_uses_the_earlier_basis() {
    // Level 0 stores basis B and field f = 0..8; level 1 stores only f = 10 + (0..8).
    let cube = "700 1 0 0\n3 0\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n\
                0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n";
    let mut fb = hdf5_pure::FileBuilder::new();
    for level in 0..2 {
        let mut lg = fb.create_group(&level.to_string());
        let mut bg = lg.create_group("B");
        if level == 0 {
            let mut basis = bg.create_group("basis");
            let text: Vec<i8> = cube.bytes().map(|b| b as i8).collect();
            basis.create_dataset("1").with_i8_data(&text);
            bg.add_group(basis.finish());
        }
        let mut fg = bg.create_group("fields");
        let mut f = fg.create_group("f");
        let values: Vec<f64> = (0..8).map(|i| f64::from(i + 10 * level)).collect();
        f.create_dataset("1").with_f64_data(&values);
        fg.add_group(f.finish());
        bg.add_group(fg.finish());
        lg.add_group(bg.finish());
        fb.add_group(lg.finish());
    }
    let dir = std::env::temp_dir().join(format!("isovox-levels-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let p = dir.join("levels.h5");
    std::fs::write(&p, fb.finish().expect("bytes")).expect("write");
    let listed = list_fields(&p);
    let first = read_ifem_with_warnings(&p, "f", None, None);
    let second = read_ifem(&p, "f", Some(1), None);
    let _ = std::fs::remove_dir_all(&dir);
    let listed = listed.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        listed.iter().map(|f| f.level).collect::<Vec<_>>(),
        vec![0, 1]
    );
    let (m0, w) = first.unwrap_or_else(|e| panic!("{e}"));
    assert!(w.iter().any(|w| w.contains("more than once")), "{w:?}");
    let m1 = second.unwrap_or_else(|e| panic!("{e}"));
    let at = |m: &Model| {
        m.blocks[0]
            .field
            .as_ref()
            .map(|f| f.eval_scalar([1.0, 1.0, 1.0]))
    };
    assert_eq!((at(&m0), at(&m1)), (Some(7.0), Some(17.0)));
}
