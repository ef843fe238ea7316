//! File formats that IGA users have: GoTools `.g2`, G+Smo XML, IFEM HDF5 results.
//!
//! [`load_model`] picks the reader by extension and builds a [`Model`]:
//! - `.g2`: dim-3 SplineVolumes are the blocks; a field comes from a second file
//!   ([`LoadOptions::field_path`], `.g2` or `.xml`) with one dim-1 volume per block on the same
//!   parameter domain.
//! - `.xml` (G+Smo): dim-3 geometries are the blocks; dim-1 geometries in the same file are paired
//!   with them in order when there are as many, or the field comes from `field_path`.
//! - `.hdf5` / `.h5` (IFEM): [`LoadOptions::field_name`] selects the field (required when the
//!   file has more than one), [`LoadOptions::level`] the time level, and
//!   [`LoadOptions::displacement`] a vector field that displaces the geometry.

// `LoadError` is large (path, location and a `SplineError` inline); the readers return it on
// every path, which clippy flags. Boxing belongs in `error.rs`.

pub mod g2;
pub mod gismo;
pub mod ifem;
pub mod vti;

use crate::deform::Displacement;
use crate::error::{LoadError, Location};
use crate::model::{Block, Model};
use crate::volume::SplineVolume;
use std::path::{Path, PathBuf};

/// What to load besides the model file itself.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadOptions {
    /// A second `.g2` (or G+Smo `.xml`) holding the field: one dim-1 volume per geometry volume,
    /// on the same parameter domain.
    pub field_path: Option<PathBuf>,
    /// The field to load from an IFEM HDF5 file (e.g. "p", "u"); for other formats, the name
    /// shown for the field (default: the field file's stem).
    pub field_name: Option<String>,
    /// The IFEM time level (default: the first level holding the field).
    pub level: Option<usize>,
    /// Displace the geometry by a vector field of the file (IFEM HDF5 results):
    /// `phi + s u`, exactly ([`crate::deform`]).
    pub displacement: Option<Displacement>,
}

/// A loaded model and what the readers warned about.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    pub model: Model,
    pub warnings: Vec<String>,
    /// The interfaces and boundary the file states (G+Smo's `<MultiPatch>`), in block indices;
    /// `None` where the file states none (GoTools and IFEM files never do).
    pub stated_topology: Option<crate::topology::StatedTopology>,
}

/// The file kinds [`load_model`] knows, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    G2,
    Gismo,
    Ifem,
}

impl FileKind {
    /// The kind of a path by its extension (case-insensitive), or a clear error.
    pub fn of(path: &Path) -> Result<Self, LoadError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("g2") => Ok(Self::G2),
            Some("xml") => Ok(Self::Gismo),
            Some("hdf5" | "h5") => Ok(Self::Ifem),
            other => Err(LoadError::parse(
                path,
                Location {
                    token: other.map(|e| format!(".{e}")),
                    ..Location::default()
                },
                format!(
                    "unknown file type {}: expected .g2 (GoTools), .xml (G+Smo) or .hdf5/.h5 (IFEM)",
                    other.map_or("(no extension)".to_string(), |e| format!("'.{e}'"))
                ),
            )),
        }
    }
}

/// Loads a model (geometry and, if there is one, a scalar field), dispatching on the extension.
pub fn load_model(path: &Path, opts: &LoadOptions) -> Result<Loaded, LoadError> {
    let kind = FileKind::of(path)?;
    let mut warnings = Vec::new();
    if kind == FileKind::Ifem {
        if opts.field_path.is_some() {
            warnings.push(format!(
                "{}: the field file is ignored for an IFEM HDF5 result",
                path.display()
            ));
        }
        let name = match &opts.field_name {
            Some(n) => n.clone(),
            None => {
                let fields = ifem::list_fields(path)?;
                let mut names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
                names.sort_unstable();
                names.dedup();
                match names.as_slice() {
                    [one] => one.to_string(),
                    _ => {
                        let list: Vec<String> = fields.iter().map(|f| f.to_string()).collect();
                        return Err(LoadError::parse(
                            path,
                            Location::default(),
                            format!(
                                "the file holds {} fields; choose one by name. Available fields: {}",
                                fields.len(),
                                if list.is_empty() {
                                    "none".to_string()
                                } else {
                                    list.join(", ")
                                }
                            ),
                        ));
                    }
                }
            }
        };
        let (model, w) = match &opts.displacement {
            Some(d) => ifem::read_ifem_displaced(path, &name, opts.level, d)?,
            None => ifem::read_ifem_with_warnings(path, &name, opts.level, None)?,
        };
        warnings.extend(w);
        return Ok(Loaded {
            model,
            warnings,
            stated_topology: None,
        });
    }
    if let Some(d) = &opts.displacement {
        return Err(LoadError::parse(
            path,
            Location::default(),
            format!(
                "the displacement {} needs a vector field, which only IFEM HDF5 results (.hdf5) carry; this {} file has none",
                d.fields,
                if kind == FileKind::G2 {
                    "GoTools .g2"
                } else {
                    "G+Smo .xml"
                }
            ),
        ));
    }
    if opts.level.is_some() {
        warnings.push(format!(
            "{}: the time level only applies to IFEM HDF5 results; ignored",
            path.display()
        ));
    }
    let mut stated_topology = None;
    let (geometry, mut fields) = match kind {
        FileKind::G2 => {
            let f = g2::read_g2_file(path)?;
            warnings.extend(f.warnings);
            let mut geo = Vec::with_capacity(f.volumes.len());
            for (i, v) in f.volumes.into_iter().enumerate() {
                if v.volume.dim() != 3 {
                    return Err(LoadError::parse(
                        path,
                        Location {
                            object: Some(i),
                            line: Some(v.line),
                            token: None,
                        },
                        format!(
                            "volume {i} has dim {}; a model file needs dim-3 geometry (pass a dim-1 file as the field file)",
                            v.volume.dim()
                        ),
                    ));
                }
                geo.push((v.volume, i, v.line));
            }
            (geo, Vec::new())
        }
        _ => {
            let f = gismo::read_gismo_file(path)?;
            warnings.extend(f.warnings);
            stated_topology = f
                .stated_topology
                .and_then(|s| stated_in_blocks(s, &f.volumes, path, &mut warnings));
            let mut geo = Vec::new();
            let mut fld = Vec::new();
            for v in f.volumes {
                match v.volume.dim() {
                    3 => geo.push((v.volume, v.geometry_index, v.line)),
                    1 => fld.push((v.volume, v.geometry_index, v.line)),
                    d => warnings.push(format!(
                        "{}: geometry {}, line {}: skipped a volume with geoDim {d} (neither geometry 3 nor field 1)",
                        path.display(),
                        v.geometry_index,
                        v.line
                    )),
                }
            }
            (geo, fld)
        }
    };
    if geometry.is_empty() {
        return Err(LoadError::parse(
            path,
            Location::default(),
            "the file holds no dim-3 spline volume to use as geometry",
        ));
    }
    let mut field_name = opts.field_name.clone();
    let mut field_source = path.to_path_buf();
    if let Some(fp) = &opts.field_path {
        if !fields.is_empty() {
            warnings.push(format!(
                "{}: the {} scalar volume(s) in the model file are replaced by the field file {}",
                path.display(),
                fields.len(),
                fp.display()
            ));
        }
        fields = read_field_file(fp, path, &mut warnings)?;
        if fields.len() != geometry.len() {
            return Err(LoadError::parse(
                fp,
                Location::default(),
                format!(
                    "the field file has {} volume(s) but the geometry file {} has {}",
                    fields.len(),
                    path.display(),
                    geometry.len()
                ),
            ));
        }
        if field_name.is_none() {
            field_name = fp.file_stem().map(|s| s.to_string_lossy().into_owned());
        }
        field_source = fp.clone();
    } else if !fields.is_empty() && fields.len() != geometry.len() {
        warnings.push(format!(
            "{}: {} scalar volume(s) do not match the {} geometry volume(s); loaded without a field",
            path.display(),
            fields.len(),
            geometry.len()
        ));
        fields.clear();
    } else if !fields.is_empty() {
        warnings.push(format!(
            "{}: paired the {} scalar (geoDim 1) volume(s) with the geometry volumes in file order",
            path.display(),
            fields.len()
        ));
        if field_name.is_none() {
            field_name = Some("field".to_string());
        }
    }
    let mut fields = fields.into_iter();
    let mut blocks = Vec::with_capacity(geometry.len());
    for (bi, (geo, gidx, gline)) in geometry.into_iter().enumerate() {
        let field = fields.next();
        let (fvol, fidx, fline) = match field {
            Some((v, i, l)) => (Some(v), Some(i), Some(l)),
            None => (None, None, None),
        };
        let block = Block::new(format!("block {bi}"), geo, fvol).map_err(|source| match (fidx, fline) {
            (Some(fi), Some(fl)) => LoadError::parse(
                &field_source,
                Location { object: Some(fi), line: Some(fl), token: None },
                format!("field volume {fi} does not fit geometry volume {gidx} (line {gline}) of {}: {source}", path.display()),
            ),
            _ => LoadError::Spline {
                path: path.to_path_buf(),
                location: Box::new(Location { object: Some(gidx), line: Some(gline), token: None }),
                error: source,
            },
        })?;
        blocks.push(block);
    }
    if blocks.iter().all(|b| b.field.is_none()) {
        field_name = None;
    }
    Ok(Loaded {
        model: Model {
            blocks,
            field_name,
            vector_name: None,
            derived: None,
        },
        warnings,
        stated_topology,
    })
}

/// A G+Smo stated topology over the file's volumes, renumbered to the blocks (the dim-3 volumes
/// in file order); `None`, with a warning, where it names a volume that is no block (a
/// multipatch of scalar fields).
fn stated_in_blocks(
    mut stated: crate::topology::StatedTopology,
    volumes: &[gismo::GismoVolume],
    path: &Path,
    warnings: &mut Vec<String>,
) -> Option<crate::topology::StatedTopology> {
    let mut block_of = Vec::with_capacity(volumes.len());
    let mut next = 0u32;
    for v in volumes {
        block_of.push((v.volume.dim() == 3).then(|| {
            next += 1;
            next - 1
        }));
    }
    let faces = stated
        .interfaces
        .iter_mut()
        .flat_map(|f| [&mut f.a, &mut f.b])
        .chain(stated.boundary.iter_mut().map(|b| &mut b.face));
    for face in faces {
        let Some(Some(block)) = block_of.get(face.block as usize).copied() else {
            warnings.push(format!(
                "{}: line {}: the <MultiPatch> names a volume that is not a geometry block; its topology is not checked",
                path.display(),
                stated.line
            ));
            return None;
        };
        face.block = block;
    }
    Some(stated)
}

/// Reads the dim-1 volumes of a field file (`.g2` or `.xml`), with (volume, object index, line).
fn read_field_file(
    fp: &Path,
    geo_path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<(SplineVolume, usize, usize)>, LoadError> {
    let vols: Vec<(SplineVolume, usize, usize)> = match FileKind::of(fp)? {
        FileKind::G2 => {
            let f = g2::read_g2_file(fp)?;
            warnings.extend(f.warnings);
            f.volumes
                .into_iter()
                .enumerate()
                .map(|(i, v)| (v.volume, i, v.line))
                .collect()
        }
        FileKind::Gismo => {
            let f = gismo::read_gismo_file(fp)?;
            warnings.extend(f.warnings);
            f.volumes
                .into_iter()
                .map(|v| (v.volume, v.geometry_index, v.line))
                .collect()
        }
        FileKind::Ifem => {
            return Err(LoadError::parse(
                fp,
                Location::default(),
                format!(
                    "an IFEM HDF5 file cannot be the field file of {}; load it as the model",
                    geo_path.display()
                ),
            ));
        }
    };
    for (v, i, line) in &vols {
        if v.dim() != 1 {
            return Err(LoadError::parse(
                fp,
                Location {
                    object: Some(*i),
                    line: Some(*line),
                    token: None,
                },
                format!(
                    "field volume {i} has dim {}, expected 1 (a scalar field for {})",
                    v.dim(),
                    geo_path.display()
                ),
            ));
        }
    }
    Ok(vols)
}
