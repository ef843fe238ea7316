//! IFEM HDF5 results (read with the pure-Rust `hdf5-pure`).
//!
//! Layout: `/<level>/<basis>/basis/<patch>` is an `int8` dataset holding the `.g2` text of the
//! patch's spline volume (patches numbered from 1), `/<level>/<basis>/fields/<name>/<patch>` an
//! `f64` dataset with the field's coefficients on that basis, `n_ctrl * components` values
//! interleaved point-major (`[ux0, uy0, uz0, ux1, ...]`). Field names may contain commas
//! (`u_x,y`). A basis is usually stored at level 0 only; a field at a later level uses the basis
//! of the latest level at or before its own. The levels are a time series: [`field_levels`]
//! lists those holding a field, and asking for a level the file lacks is an error listing the
//! levels it has.
//!
//! The geometry of a patch is its basis' own volume; the field is a dim-1 volume on the same
//! knots (and weights, for a NURBS basis).
//!
//! A displacement ([`read_ifem_displaced`]) is a vector field with 3 components (`u`), or three
//! scalar fields, each a volume on its own basis; the geometry of the shown field's basis is
//! displaced by it exactly ([`crate::deform`]), at the shown field's level.

use crate::deform::{self, Displacement, VectorFields};
use crate::error::{LoadError, Location, SplineError};
use crate::formats::g2::read_g2;
use crate::model::{Block, Model};
use crate::volume::SplineVolume;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod vector;

pub use vector::read_displacement;
use vector::vector_volumes;

/// One field of an IFEM result file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IfemField {
    /// Time level (the top group's number).
    pub level: usize,
    /// Name of the basis the field lives on (e.g. "Stokes-1").
    pub basis: String,
    /// Field name (e.g. "u", "p", "u_x,y").
    pub name: String,
    /// Number of patches it has values on.
    pub patches: usize,
    /// Components per control point (1 for scalars, 3 for a 3D vector).
    pub components: usize,
}

impl std::fmt::Display for IfemField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "'{}' (level {}, basis {}, {} patch",
            self.name, self.level, self.basis, self.patches
        )?;
        if self.patches != 1 {
            f.write_str("es")?;
        }
        if self.components != 1 {
            write!(f, ", {} components", self.components)?;
        }
        f.write_str(")")
    }
}

/// The patches of a basis: (patch number, volume).
type Patches = [(usize, SplineVolume)];

/// An open result file and the patches of the bases read so far.
struct Ifem<'p> {
    path: &'p Path,
    file: hdf5_pure::File,
    /// Bytes of the file, the bound on what a dataset may claim to hold.
    file_size: u64,
    /// Bases by (level the basis is stored at, name).
    bases: BTreeMap<(usize, String), Vec<(usize, SplineVolume)>>,
}

impl std::fmt::Debug for Ifem<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ifem")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

fn err(path: &Path, dataset: &str, message: impl std::fmt::Display) -> LoadError {
    LoadError::parse(
        path,
        Location {
            object: None,
            line: None,
            token: Some(dataset.to_string()),
        },
        message.to_string(),
    )
}

/// Numbered children (levels, patches), sorted, with names that are not numbers left out.
fn numbered(names: Vec<String>) -> Vec<(usize, String)> {
    let mut v: Vec<(usize, String)> = names
        .into_iter()
        .filter_map(|n| n.parse::<usize>().ok().map(|i| (i, n)))
        .collect();
    v.sort();
    v
}

impl<'p> Ifem<'p> {
    fn open(path: &'p Path) -> Result<Self, LoadError> {
        let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
            path: path.to_path_buf(),
            error: source,
        })?;
        if !hdf5_pure::is_hdf5_bytes(&bytes) {
            return Err(err(path, "/", "not an HDF5 file (no HDF5 signature)"));
        }
        let file_size = bytes.len() as u64;
        let file = hdf5_pure::File::from_bytes(bytes)
            .map_err(|e| err(path, "/", format!("cannot open HDF5: {e}")))?;
        Ok(Self {
            path,
            file,
            file_size,
            bases: BTreeMap::new(),
        })
    }

    fn h5<T>(&self, what: &str, r: Result<T, hdf5_pure::Error>) -> Result<T, LoadError> {
        r.map_err(|e| err(self.path, what, e))
    }

    fn subgroups(&self, group: &str) -> Result<Vec<String>, LoadError> {
        let g = self.h5(group, self.file.group(group))?;
        self.h5(group, g.groups())
    }

    fn datasets(&self, group: &str) -> Result<Vec<String>, LoadError> {
        let g = self.h5(group, self.file.group(group))?;
        self.h5(group, g.datasets())
    }

    fn has_group(&self, group: &str) -> bool {
        self.file.group(group).is_ok()
    }

    fn levels(&self) -> Result<Vec<usize>, LoadError> {
        Ok(numbered(self.subgroups("/")?)
            .into_iter()
            .map(|l| l.0)
            .collect())
    }

    /// The level at or before `level` that stores basis `basis`.
    fn basis_level(&self, level: usize, basis: &str) -> Result<Option<usize>, LoadError> {
        let levels = self.levels()?;
        Ok(levels
            .into_iter()
            .rev()
            .filter(|&l| l <= level)
            .find(|l| self.has_group(&format!("/{l}/{basis}/basis"))))
    }

    /// The patches (number, volume) of a basis as seen from `level`.
    fn basis(&mut self, level: usize, basis: &str) -> Result<(usize, &Patches), LoadError> {
        let Some(bl) = self.basis_level(level, basis)? else {
            return Err(err(
                self.path,
                &format!("/{level}/{basis}/basis"),
                format!("basis '{basis}' is stored neither at level {level} nor before it"),
            ));
        };
        let key = (bl, basis.to_string());
        if !self.bases.contains_key(&key) {
            let group = format!("/{bl}/{basis}/basis");
            let mut patches = Vec::new();
            for (num, name) in numbered(self.datasets(&group)?) {
                let ds_path = format!("{group}/{name}");
                self.check_size(&ds_path, 1)?;
                let ds = self.h5(&ds_path, self.file.dataset(&ds_path))?;
                let raw = self.h5(&ds_path, ds.read_i8())?;
                let bytes: Vec<u8> = raw
                    .into_iter()
                    .map(|b| b as u8)
                    .take_while(|&b| b != 0)
                    .collect();
                let text = String::from_utf8(bytes).map_err(|e| {
                    err(
                        self.path,
                        &ds_path,
                        format!(
                            "basis text is not UTF-8 (bad byte at {})",
                            e.utf8_error().valid_up_to()
                        ),
                    )
                })?;
                let g2_path = PathBuf::from(format!("{}:{ds_path}", self.path.display()));
                let g2 = read_g2(&text, &g2_path)?;
                let mut vols = g2.volumes.into_iter();
                let (Some(v), None) = (vols.next(), vols.next()) else {
                    return Err(err(
                        self.path,
                        &ds_path,
                        "basis must hold exactly one SplineVolume",
                    ));
                };
                patches.push((num, v.volume));
            }
            if patches.is_empty() {
                return Err(err(self.path, &group, "basis group has no patches"));
            }
            self.bases.insert(key.clone(), patches);
        }
        let patches = self.bases.get(&key).map(Vec::as_slice).unwrap_or(&[]);
        Ok((bl, patches))
    }

    /// Length of a 1-D (or any-rank) dataset without reading it.
    fn len(&self, ds_path: &str) -> Result<usize, LoadError> {
        let ds = self.h5(ds_path, self.file.dataset(ds_path))?;
        let shape = self.h5(ds_path, ds.shape())?;
        shape
            .iter()
            .try_fold(1u64, |a, &b| a.checked_mul(b))
            .and_then(|n| usize::try_from(n).ok())
            .ok_or_else(|| {
                err(
                    self.path,
                    ds_path,
                    format!("dataset shape {shape:?} is too large"),
                )
            })
    }

    /// Checks that the dataset's shape fits what the file can hold (`elem` bytes per value, at
    /// most deflate's 1032:1 ratio), so that a corrupt shape is an error, not an absurd
    /// allocation.
    fn check_size(&self, ds_path: &str, elem: u64) -> Result<usize, LoadError> {
        let n = self.len(ds_path)?;
        let bytes = (n as u64).saturating_mul(elem);
        let max = self
            .file_size
            .saturating_mul(MAX_COMPRESSION)
            .saturating_add(1 << 20);
        if bytes > max {
            return Err(err(
                self.path,
                ds_path,
                format!(
                    "the dataset claims {n} values ({bytes} bytes), more than the file of {} bytes can hold: the HDF5 structure is corrupt",
                    self.file_size
                ),
            ));
        }
        Ok(n)
    }

    fn fields(&mut self) -> Result<Vec<IfemField>, LoadError> {
        let mut out = Vec::new();
        for level in self.levels()? {
            for basis in self.subgroups(&format!("/{level}"))? {
                let fgroup = format!("/{level}/{basis}/fields");
                if !self.has_group(&fgroup) {
                    continue;
                }
                let names = self.subgroups(&fgroup)?;
                if names.is_empty() {
                    continue;
                }
                let (bl, patches) = self.basis(level, &basis)?;
                let patches: Vec<(usize, usize)> =
                    patches.iter().map(|(n, v)| (*n, v.num_ctrl())).collect();
                for name in names {
                    let group = format!("{fgroup}/{name}");
                    let fp = numbered(self.datasets(&group)?);
                    let Some((num, ds)) = fp.first() else {
                        continue;
                    };
                    let ds_path = format!("{group}/{ds}");
                    let len = self.len(&ds_path)?;
                    let nctrl = patches
                        .iter()
                        .find(|p| p.0 == *num)
                        .map(|p| p.1)
                        .ok_or_else(|| {
                            err(
                                self.path,
                                &ds_path,
                                format!("patch {num} has no basis in /{bl}/{basis}/basis"),
                            )
                        })?;
                    out.push(IfemField {
                        level,
                        basis: basis.clone(),
                        name,
                        patches: fp.len(),
                        components: if nctrl > 0 && len % nctrl == 0 {
                            len / nctrl
                        } else {
                            0
                        },
                    });
                }
            }
        }
        Ok(out)
    }
}

/// One patch's values of a field, read and checked against its basis.
struct PatchValues {
    number: usize,
    /// The patch's volume of the field's basis.
    basis: SplineVolume,
    dataset: String,
    /// `components` values per control point, point-major.
    values: Vec<f64>,
}

impl Ifem<'_> {
    /// Every patch's values of `field`, each count checked (a multiple of the basis size names
    /// its dataset before anything is said about components).
    fn patch_values(&mut self, field: &IfemField) -> Result<Vec<PatchValues>, LoadError> {
        let (level, basis, name, comps) =
            (field.level, &field.basis, &field.name, field.components);
        let (bl, patches) = self.basis(level, basis)?;
        let patches = patches.to_vec();
        let mut data = Vec::with_capacity(patches.len());
        for (num, geom) in patches {
            let ds_path = format!("/{level}/{basis}/fields/{name}/{num}");
            let basis_path = format!("/{bl}/{basis}/basis/{num}");
            self.check_size(&ds_path, 8)?;
            let ds = self.h5(&ds_path, self.file.dataset(&ds_path))?;
            let values = self.h5(&ds_path, ds.read_f64())?;
            let n = geom.num_ctrl();
            if comps == 0 || values.len() != n * comps {
                let message = if values.len() % n.max(1) != 0 || values.is_empty() {
                    format!(
                        "the dataset has {} values, which is not a positive multiple of the {n} control points of the basis {basis_path}",
                        values.len()
                    )
                } else {
                    format!(
                        "the dataset has {} values, but the basis {basis_path} has {n} control points x {comps} component(s) = {}",
                        values.len(),
                        n * comps
                    )
                };
                return Err(err(self.path, &ds_path, message));
            }
            data.push(PatchValues {
                number: num,
                basis: geom,
                dataset: ds_path,
                values,
            });
        }
        Ok(data)
    }
}

/// Deflate's largest compression ratio: a dataset holds at most this many bytes per file byte.
const MAX_COMPRESSION: u64 = 1032;

thread_local! {
    /// Nesting depth of [`guarded`] calls on this thread: panics inside are caught and reported
    /// as errors, so the panic hook stays quiet for them.
    static GUARDED: std::cell::Cell<u32> = const { std::cell::Cell::new(0) };
}

/// Runs `f`, which calls the HDF5 reader, turning a panic inside it (hdf5-pure on a corrupt
/// file) into an error naming the file: no panic escapes this module. The panic hook is chained
/// once so that a caught panic prints nothing; other panics print as before.
fn guarded<T>(path: &Path, f: impl FnOnce() -> Result<T, LoadError>) -> Result<T, LoadError> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if GUARDED.with(std::cell::Cell::get) == 0 {
                previous(info);
            }
        }));
    });
    GUARDED.with(|g| g.set(g.get() + 1));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    GUARDED.with(|g| g.set(g.get().saturating_sub(1)));
    r.unwrap_or_else(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".into());
        Err(err(
            path,
            "/",
            format!("the HDF5 structure is corrupt (the HDF5 reader failed: {what})"),
        ))
    })
}

/// Lists the fields of an IFEM HDF5 result: level, basis, name, patch count and components.
pub fn list_fields(path: &Path) -> Result<Vec<IfemField>, LoadError> {
    guarded(path, || Ifem::open(path)?.fields())
}

/// The time levels that hold field `field`, ascending: the series `isovox animate` and the
/// app's time slider step through. No level holding it is an error listing the file's fields.
pub fn field_levels(path: &Path, field: &str) -> Result<Vec<usize>, LoadError> {
    let fields = list_fields(path)?;
    let mut levels: Vec<usize> = fields
        .iter()
        .filter(|f| f.name == field)
        .map(|f| f.level)
        .collect();
    levels.sort_unstable();
    levels.dedup();
    if levels.is_empty() {
        let message = format!(
            "field '{field}' not found; available fields: {}",
            field_list(&fields)
        );
        return Err(err(path, field, message));
    }
    Ok(levels)
}

/// "the file has levels 0, 1" (or "level 0", or "no levels"), for errors about a level.
fn levels_phrase(levels: &[usize]) -> String {
    let list: Vec<String> = levels.iter().map(usize::to_string).collect();
    match levels.len() {
        0 => "the file has no levels".to_string(),
        1 => format!("the file has level {}", list[0]),
        _ => format!("the file has levels {}", list.join(", ")),
    }
}

/// Reads field `field` of an IFEM HDF5 result as a model: one block per patch, geometry the
/// basis' own volume, field a dim-1 volume on the same basis. `level` defaults to the first
/// level holding the field; `component` to 0 for a multi-component field. See
/// [`read_ifem_with_warnings`] for the warnings (e.g. which component was chosen).
pub fn read_ifem(
    path: &Path,
    field: &str,
    level: Option<usize>,
    component: Option<usize>,
) -> Result<Model, LoadError> {
    Ok(read_ifem_with_warnings(path, field, level, component)?.0)
}

/// [`read_ifem`] with the warnings it made.
pub fn read_ifem_with_warnings(
    path: &Path,
    field: &str,
    level: Option<usize>,
    component: Option<usize>,
) -> Result<(Model, Vec<String>), LoadError> {
    guarded(path, || {
        read_ifem_unguarded(path, field, level, component, None)
    })
}

/// [`read_ifem_with_warnings`] (component 0 of a multi-component field) with the geometry
/// displaced: `phi + s u` exactly ([`deform::displace_model`]) for the vector field (or three
/// scalar fields) `displacement.fields` at the shown field's level, on whatever basis it lives.
/// Errors name the file, the displacement and the block: a missing field (listing those there
/// are), a wrong component count, a basis that cannot be brought to the geometry's, a fold.
pub fn read_ifem_displaced(
    path: &Path,
    field: &str,
    level: Option<usize>,
    displacement: &Displacement,
) -> Result<(Model, Vec<String>), LoadError> {
    guarded(path, || {
        read_ifem_unguarded(path, field, level, None, Some(displacement))
    })
}

fn read_ifem_unguarded(
    path: &Path,
    field: &str,
    level: Option<usize>,
    component: Option<usize>,
    displacement: Option<&Displacement>,
) -> Result<(Model, Vec<String>), LoadError> {
    let mut h = Ifem::open(path)?;
    if let Some(l) = level {
        let levels = h.levels()?;
        if !levels.contains(&l) {
            let message = format!(
                "field '{field}' not found at level {l}: level {l} does not exist; {}",
                levels_phrase(&levels)
            );
            return Err(err(path, &format!("/{l}"), message));
        }
    }
    let all = h.fields()?;
    let mut warnings = Vec::new();
    let (field, component) = match component {
        Some(c) => (field, Some(c)),
        None => component_of(&all, field),
    };
    let vector = component
        .is_none()
        .then(|| vector::as_vector(&all, field, level))
        .flatten();
    let shown = match vector {
        Some(v) => vector_blocks(&mut h, &all, field, &v, level, &mut warnings)?,
        None => scalar_blocks(&mut h, &all, field, level, component, &mut warnings)?,
    };
    let Some(d) = displacement else {
        return Ok((shown.model, warnings));
    };
    let u = vector_volumes(
        &mut h,
        &all,
        &d.fields,
        Some(shown.level),
        "displacement field",
        &mut warnings,
    )?;
    let mut by_block = Vec::with_capacity(shown.numbers.len());
    for num in &shown.numbers {
        match u.iter().find(|(n, _)| n == num) {
            Some((_, v)) => by_block.push(v.clone()),
            None => {
                return Err(err(
                    path,
                    &d.fields.to_string(),
                    format!(
                        "the displacement {} has no values on patch {num} of the field '{field}' (it has patches {:?})",
                        d.fields,
                        u.iter().map(|p| p.0).collect::<Vec<_>>()
                    ),
                ));
            }
        }
    }
    let model = deform::displace_model(&shown.model, &by_block, &d.fields.to_string(), d.scale)
        .map_err(|e| LoadError::parse(path, Location::default(), e.to_string()))?;
    Ok((model, warnings))
}

/// `name` as `BASE[k]`, component k of the field BASE, where the file has no field named
/// `name` itself but one named BASE (the name [`scalar_blocks`] gives a component); else `name`.
fn component_of<'n>(all: &[IfemField], name: &'n str) -> (&'n str, Option<usize>) {
    let whole = (name, None);
    if all.iter().any(|f| f.name == name) {
        return whole;
    }
    let Some((base, k)) = name.strip_suffix(']').and_then(|n| n.rsplit_once('[')) else {
        return whole;
    };
    match k.parse::<usize>() {
        Ok(k) if all.iter().any(|f| f.name == base) => (base, Some(k)),
        _ => whole,
    }
}

/// The model of a shown field: its blocks, their patch numbers, and the field's level.
struct ShownField {
    model: Model,
    numbers: Vec<usize>,
    level: usize,
}

/// The model of the scalar field `field` (component `component` of a multi-component field;
/// default 0, with a warning).
fn scalar_blocks(
    h: &mut Ifem<'_>,
    all: &[IfemField],
    field: &str,
    level: Option<usize>,
    component: Option<usize>,
    warnings: &mut Vec<String>,
) -> Result<ShownField, LoadError> {
    let path = h.path;
    let chosen = find_field(path, all, field, level, warnings)?;
    let comps = chosen.components;
    let (level, basis) = (chosen.level, chosen.basis.clone());
    let data = h.patch_values(&chosen)?;
    let comp = match component {
        Some(c) if c < comps => c,
        Some(c) => {
            return Err(err(
                path,
                &format!("/{level}/{basis}/fields/{field}"),
                format!("field '{field}' has {comps} component(s); component {c} does not exist"),
            ));
        }
        None => {
            if comps > 1 {
                warnings.push(format!(
                    "{}: field '{field}' has {comps} components; showing component 0 (choose one as {field}[k])",
                    path.display()
                ));
            }
            0
        }
    };
    let mut blocks = Vec::with_capacity(data.len());
    let mut numbers = Vec::with_capacity(data.len());
    for p in data {
        let coefs: Vec<f64> = p
            .values
            .iter()
            .skip(comp)
            .step_by(comps.max(1))
            .copied()
            .collect();
        let spline_err = spline_error(path, p.number, &p.dataset);
        let fieldvol = SplineVolume::new(
            p.basis.knots().clone(),
            1,
            coefs,
            p.basis.weights().map(<[f64]>::to_vec),
        )
        .map_err(spline_err)?;
        let block = Block::new(format!("patch {}", p.number), p.basis, Some(fieldvol))
            .map_err(spline_error(path, p.number, &p.dataset))?;
        blocks.push(block);
        numbers.push(p.number);
    }
    let field_name = if comps > 1 {
        format!("{field}[{comp}]")
    } else {
        field.to_string()
    };
    let model = Model {
        blocks,
        field_name: Some(field_name),
        vector_name: None,
        derived: None,
    };
    Ok(ShownField {
        model,
        numbers,
        level,
    })
}

/// The model of the vector field `vector` (named `field`): the geometry of its (first
/// component's) basis, the vector on whatever basis it lives, no scalar field.
fn vector_blocks(
    h: &mut Ifem<'_>,
    all: &[IfemField],
    field: &str,
    vector: &VectorFields,
    level: Option<usize>,
    warnings: &mut Vec<String>,
) -> Result<ShownField, LoadError> {
    let path = h.path;
    let first = match vector::resolve(path, all, vector, level, "vector field")? {
        vector::Resolved::Vector(name) => name,
        vector::Resolved::Components([x, _, _]) => x,
    };
    let chosen = find_field(path, all, &first, level, warnings)?;
    let level = chosen.level;
    let data = h.patch_values(&chosen)?;
    let u = vector_volumes(h, all, vector, Some(level), "vector field", warnings)?;
    let mut blocks = Vec::with_capacity(data.len());
    let mut numbers = Vec::with_capacity(data.len());
    for p in data {
        let Some((_, v)) = u.iter().find(|(n, _)| *n == p.number) else {
            return Err(err(
                path,
                field,
                format!(
                    "the vector field {vector} has no values on patch {} of the basis of '{first}'",
                    p.number
                ),
            ));
        };
        let block = Block::new(format!("patch {}", p.number), p.basis, None)
            .and_then(|b| b.with_vector(Some(v.clone())))
            .map_err(spline_error(path, p.number, &p.dataset))?;
        blocks.push(block);
        numbers.push(p.number);
    }
    let model = Model {
        blocks,
        field_name: None,
        vector_name: Some(field.to_string()),
        derived: None,
    };
    Ok(ShownField {
        model,
        numbers,
        level,
    })
}

/// A [`LoadError::Spline`] naming patch `num` and its dataset.
fn spline_error(path: &Path, num: usize, dataset: &str) -> impl Fn(SplineError) -> LoadError {
    let (path, dataset) = (path.to_path_buf(), dataset.to_string());
    move |source| LoadError::Spline {
        path: path.clone(),
        location: Box::new(Location {
            object: Some(num.saturating_sub(1)),
            line: None,
            token: Some(dataset.clone()),
        }),
        error: source,
    }
}

/// The field named `field` (at `level` if given): the first such, with a warning where there
/// are more; an error listing the file's fields where there is none.
fn find_field(
    path: &Path,
    all: &[IfemField],
    field: &str,
    level: Option<usize>,
    warnings: &mut Vec<String>,
) -> Result<IfemField, LoadError> {
    let mut matches: Vec<&IfemField> = all
        .iter()
        .filter(|f| f.name == field && level.is_none_or(|l| f.level == l))
        .collect();
    if matches.is_empty() {
        let at = match level {
            Some(l) => format!(" at level {l}"),
            None => String::new(),
        };
        return Err(err(
            path,
            field,
            format!(
                "field '{field}' not found{at}; available fields: {}",
                field_list(all)
            ),
        ));
    }
    let chosen = matches.remove(0);
    if !matches.is_empty() {
        let others: Vec<String> = matches.iter().map(|f| f.to_string()).collect();
        warnings.push(format!(
            "{}: field '{field}' exists more than once; using {chosen} (others: {}); pass a level to choose",
            path.display(),
            others.join(", ")
        ));
    }
    Ok(chosen.clone())
}

/// The fields as a message lists them (`none` for none).
fn field_list(all: &[IfemField]) -> String {
    if all.is_empty() {
        "none".to_string()
    } else {
        all.iter()
            .map(|f| f.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A panic inside the HDF5 reader (none is known in hdf5-pure 0.47, whose fuzzing in
    /// `tests/fuzz.rs` finds only errors) becomes an error naming the file.
    #[test]
    fn a_panic_in_the_reader_is_an_error() {
        let p = Path::new("broken.hdf5");
        let r: Result<(), LoadError> = guarded(p, || panic!("index out of bounds"));
        let e = r.expect_err("caught").to_string();
        assert_eq!(
            e,
            "broken.hdf5: token '/': the HDF5 structure is corrupt (the HDF5 reader failed: index out of bounds)"
        );
        let r: Result<(), LoadError> = guarded(p, || panic!("{} of {}", 3, 4));
        assert!(
            r.expect_err("caught")
                .to_string()
                .ends_with("failed: 3 of 4)")
        );
        // Not guarded any more: the counter is back to 0.
        assert_eq!(GUARDED.with(std::cell::Cell::get), 0);
        assert_eq!(guarded(p, || Ok(5)).ok(), Some(5));
    }
}
