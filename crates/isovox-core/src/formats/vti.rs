//! VTK XML ImageData (`.vti`) writer, so a voxel grid opens in ParaView.
//!
//! Arrays are point data on the voxel centres (origin = centre of voxel (0, 0, 0)), stored as
//! raw appended data (`<AppendedData encoding="raw">`, a UInt64 byte count before each array),
//! which every VTK reader since 5.x understands and which needs no base64 or compression.

use std::io::Write;

/// One point-data array.
#[derive(Debug)]
pub enum VtiData<'a> {
    Float32(&'a [f32]),
    UInt8(&'a [u8]),
}

impl VtiData<'_> {
    fn type_name(&self) -> &'static str {
        match self {
            VtiData::Float32(_) => "Float32",
            VtiData::UInt8(_) => "UInt8",
        }
    }
    fn byte_len(&self) -> usize {
        match self {
            VtiData::Float32(d) => d.len() * 4,
            VtiData::UInt8(d) => d.len(),
        }
    }
    fn len(&self) -> usize {
        match self {
            VtiData::Float32(d) => d.len(),
            VtiData::UInt8(d) => d.len(),
        }
    }
}

/// Writes an ImageData file with `res` points, the first array the active scalars.
pub fn write_vti(
    w: &mut impl Write,
    origin: [f64; 3],
    spacing: [f64; 3],
    res: [u32; 3],
    arrays: &[(&str, VtiData<'_>)],
) -> std::io::Result<()> {
    let n: usize = res.iter().map(|&r| r as usize).product();
    for (name, a) in arrays {
        if a.len() != n {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("array '{name}' has {} values for {n} points", a.len()),
            ));
        }
    }
    let ext = format!(
        "0 {} 0 {} 0 {}",
        res[0].max(1) - 1,
        res[1].max(1) - 1,
        res[2].max(1) - 1
    );
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    )?;
    writeln!(
        w,
        "  <ImageData WholeExtent=\"{ext}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\">",
        origin[0], origin[1], origin[2], spacing[0], spacing[1], spacing[2]
    )?;
    writeln!(w, "    <Piece Extent=\"{ext}\">")?;
    let scalars = arrays.first().map(|a| a.0).unwrap_or("");
    writeln!(w, "      <PointData Scalars=\"{scalars}\">")?;
    let mut offset = 0usize;
    for (name, a) in arrays {
        writeln!(
            w,
            "        <DataArray type=\"{}\" Name=\"{name}\" format=\"appended\" offset=\"{offset}\"/>",
            a.type_name()
        )?;
        offset += 8 + a.byte_len();
    }
    writeln!(w, "      </PointData>")?;
    writeln!(w, "    </Piece>")?;
    writeln!(w, "  </ImageData>")?;
    write!(w, "  <AppendedData encoding=\"raw\">\n   _")?;
    for (_, a) in arrays {
        w.write_all(&(a.byte_len() as u64).to_le_bytes())?;
        match a {
            VtiData::Float32(d) => {
                for v in *d {
                    w.write_all(&v.to_le_bytes())?;
                }
            }
            VtiData::UInt8(d) => w.write_all(d)?,
        }
    }
    writeln!(w, "\n  </AppendedData>")?;
    writeln!(w, "</VTKFile>")?;
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn layout_offsets_and_sizes() {
        let f = [1.0f32, f32::NAN, 3.0, 4.0];
        let v = [1u8, 0, 1, 1];
        let mut out = Vec::new();
        write_vti(
            &mut out,
            [0.0; 3],
            [1.0; 3],
            [2, 2, 1],
            &[
                ("field", VtiData::Float32(&f)),
                ("valid", VtiData::UInt8(&v)),
            ],
        )
        .unwrap();
        let text = String::from_utf8_lossy(&out);
        assert!(text.contains("WholeExtent=\"0 1 0 1 0 0\""));
        assert!(text.contains("Name=\"valid\" format=\"appended\" offset=\"24\""));
        let marker = b"encoding=\"raw\">\n   _";
        let start = out
            .windows(marker.len())
            .position(|w| w == marker)
            .expect("appended data marker")
            + marker.len();
        assert_eq!(
            u64::from_le_bytes(out[start..start + 8].try_into().unwrap()),
            16
        );
        assert_eq!(
            f32::from_le_bytes(out[start + 8..start + 12].try_into().unwrap()),
            1.0
        );
        assert!(f32::from_le_bytes(out[start + 12..start + 16].try_into().unwrap()).is_nan());
        assert_eq!(
            u64::from_le_bytes(out[start + 24..start + 32].try_into().unwrap()),
            4
        );
        assert_eq!(&out[start + 32..start + 36], &v);
        let mut bad = Vec::new();
        assert!(
            write_vti(
                &mut bad,
                [0.0; 3],
                [1.0; 3],
                [3, 1, 1],
                &[("f", VtiData::Float32(&f))]
            )
            .is_err()
        );
    }
}
