//! A vector field in an IFEM result (a displacement, or a field shown by its magnitude): its
//! names resolved against the file's fields (one vector field, or three scalar ones whose names
//! may hold commas) and read per patch.

use super::*;

/// What [`vector_volumes`] resolved a vector field's names to.
pub(super) enum Resolved {
    Vector(String),
    Components([String; 3]),
}

/// The names of a vector field (`role`: "displacement field", "vector field") resolved against the
/// file's fields at `level`: a field of that name, else three field names joined by commas
/// (names may hold commas themselves).
pub(super) fn resolve(
    path: &Path,
    all: &[IfemField],
    fields: &VectorFields,
    level: Option<usize>,
    role: &str,
) -> Result<Resolved, LoadError> {
    let name = match fields {
        VectorFields::Components(c) => return Ok(Resolved::Components(c.clone())),
        VectorFields::Named(n) => n,
    };
    let exists = |n: &str| {
        all.iter()
            .any(|f| f.name == n && level.is_none_or(|l| f.level == l))
    };
    if exists(name) {
        return Ok(Resolved::Vector(name.clone()));
    }
    let commas: Vec<usize> = name.match_indices(',').map(|(i, _)| i).collect();
    for (a, &i) in commas.iter().enumerate() {
        for &j in &commas[a + 1..] {
            let parts = [&name[..i], &name[i + 1..j], &name[j + 1..]];
            if parts.iter().all(|p| exists(p)) {
                return Ok(Resolved::Components(parts.map(str::to_string)));
            }
        }
    }
    let vectors: Vec<String> = all
        .iter()
        .filter(|f| f.components == 3)
        .map(|f| f.to_string())
        .collect();
    Err(err(
        path,
        name,
        format!(
            "the {role} '{name}' is not in the file (one field with 3 components, or three scalar fields X,Y,Z); vector fields: {}; all fields: {}",
            if vectors.is_empty() {
                "none".to_string()
            } else {
                vectors.join(", ")
            },
            field_list(all)
        ),
    ))
}

/// `name` as a vector field where it is one at `level`: a field with 3 components, or (no
/// field of that name) three scalar fields joined by commas; `None` otherwise (a scalar, a
/// field of another component count, or no such field: the scalar path says which).
pub(super) fn as_vector(
    all: &[IfemField],
    name: &str,
    level: Option<usize>,
) -> Option<VectorFields> {
    let at = |f: &&IfemField| f.name == name && level.is_none_or(|l| f.level == l);
    match all.iter().find(at) {
        Some(f) => (f.components == 3).then(|| VectorFields::Named(name.to_string())),
        None => name
            .contains(',')
            .then(|| VectorFields::Named(name.to_string()))
            .filter(|v| resolve(Path::new(""), all, v, level, "").is_ok()),
    }
}

/// Per patch (number, dim-3 volume on its basis) of the vector field `fields` at `level`;
/// `role` names it in errors ("displacement field", "vector field").
pub(super) fn vector_volumes(
    h: &mut Ifem<'_>,
    all: &[IfemField],
    fields: &VectorFields,
    level: Option<usize>,
    role: &str,
    warnings: &mut Vec<String>,
) -> Result<PatchVolumes, LoadError> {
    let path = h.path;
    let components = match resolve(path, all, fields, level, role)? {
        Resolved::Vector(name) => {
            let f = find_field(path, all, &name, level, warnings)?;
            if f.components != 3 {
                return Err(err(
                    path,
                    &name,
                    format!(
                        "the {role} {f} has {} component(s), not 3: name a vector field, or three scalar fields as X,Y,Z",
                        f.components
                    ),
                ));
            }
            return h
                .patch_values(&f)?
                .into_iter()
                .map(|p| {
                    let v = SplineVolume::new(
                        p.basis.knots().clone(),
                        3,
                        p.values,
                        p.basis.weights().map(<[f64]>::to_vec),
                    )
                    .map_err(spline_error(path, p.number, &p.dataset))?;
                    Ok((p.number, v))
                })
                .collect();
        }
        Resolved::Components(names) => names,
    };
    // Three scalars, each on its own basis: per patch, the vector on their common one.
    let mut per_component = Vec::with_capacity(3);
    for name in &components {
        let f = find_field(path, all, name, level, warnings)?;
        if f.components != 1 {
            return Err(err(
                path,
                name,
                format!(
                    "the {role} component {f} has {} components; each of the three must be a scalar field",
                    f.components
                ),
            ));
        }
        let mut vols = Vec::new();
        for p in h.patch_values(&f)? {
            let v = SplineVolume::new(
                p.basis.knots().clone(),
                1,
                p.values,
                p.basis.weights().map(<[f64]>::to_vec),
            )
            .map_err(spline_error(path, p.number, &p.dataset))?;
            vols.push((p.number, v));
        }
        per_component.push(vols);
    }
    let mut out = Vec::new();
    for (num, x) in &per_component[0] {
        let find = |c: usize| {
            per_component[c]
                .iter()
                .find(|(n, _)| n == num)
                .map(|p| &p.1)
                .ok_or_else(|| {
                    err(
                        path,
                        &components[c],
                        format!(
                            "the {role} component '{}' has no values on patch {num}, which '{}' has",
                            components[c], components[0]
                        ),
                    )
                })
        };
        let v = deform::vector_from_components([x, find(1)?, find(2)?]).map_err(|e| {
            err(
                path,
                &components.join(","),
                format!("patch {num}: the {role} components: {e}"),
            )
        })?;
        out.push((*num, v));
    }
    Ok(out)
}

/// Volumes per patch: (patch number, volume).
pub type PatchVolumes = Vec<(usize, SplineVolume)>;

/// Per patch of a displacement (number, dim-3 volume on its own basis), as [`read_ifem`] with
/// a displacement reads it: for a slider's range, or to inspect it. `level` defaults to the
/// first level holding each field.
pub fn read_displacement(
    path: &Path,
    fields: &VectorFields,
    level: Option<usize>,
) -> Result<(PatchVolumes, Vec<String>), LoadError> {
    guarded(path, || {
        let mut h = Ifem::open(path)?;
        let all = h.fields()?;
        let mut warnings = Vec::new();
        let u = vector_volumes(
            &mut h,
            &all,
            fields,
            level,
            "displacement field",
            &mut warnings,
        )?;
        Ok((u, warnings))
    })
}
