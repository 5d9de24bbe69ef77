//! MetaImage headers: `Key = Value` lines ending with `ElementDataFile`, which names the data
//! file (`.mhd`) or says `LOCAL` for data right after the header (`.mha`).
use super::{
    ByteSkip, Encoding, Endian, Field, Header, Piece, ScalarType, axes, check_spacing,
    header_lines, parse_numbers, positive_sizes,
};
use crate::error::SceneError;
use glam::DVec3;
use std::collections::HashMap;
use std::path::Path;

fn scalar_type(name: &str) -> Result<ScalarType, String> {
    Ok(match name {
        "MET_UCHAR" => ScalarType::U8,
        "MET_CHAR" => ScalarType::I8,
        "MET_USHORT" => ScalarType::U16,
        "MET_SHORT" => ScalarType::I16,
        "MET_UINT" => ScalarType::U32,
        "MET_INT" => ScalarType::I32,
        "MET_FLOAT" => ScalarType::F32,
        "MET_DOUBLE" => ScalarType::F64,
        _ => {
            return Err(format!(
                "`{name}` is not a supported element type; expected MET_UCHAR, MET_CHAR, \
                 MET_USHORT, MET_SHORT, MET_UINT, MET_INT, MET_FLOAT or MET_DOUBLE"
            ));
        }
    })
}

/// Parse a MetaImage header (and find local data) from a file's bytes.
pub(crate) fn parse(path: &Path, bytes: &[u8]) -> Result<Header, SceneError> {
    let err = |line: Option<usize>, field: &str, message: String| {
        SceneError::volume_file(path, line, field, message)
    };
    let mut fields: HashMap<String, (usize, String)> = HashMap::new();
    let mut data_start = None;
    for (line_no, raw, next) in header_lines(bytes) {
        // Anything but `Key = Value` before `ElementDataFile` means the header lacks it.
        let not_a_field = || {
            err(
                None,
                "ElementDataFile",
                format!(
                    "missing; expected `ElementDataFile = LOCAL` or a data file name as the \
                     header's last field (line {line_no} is not `Key = Value`)"
                ),
            )
        };
        let text = std::str::from_utf8(raw).map_err(|_| not_a_field())?.trim();
        if text.is_empty() {
            continue;
        }
        let Some((key, value)) = text.split_once('=') else {
            return Err(not_a_field());
        };
        let key = key.trim().to_string();
        if let Some((first, _)) = fields.get(&key) {
            return Err(err(
                Some(line_no),
                &key,
                format!("given twice (first on line {first}); keep one"),
            ));
        }
        let last = key == "ElementDataFile";
        fields.insert(key, (line_no, value.trim().to_string()));
        if last {
            data_start = Some(next);
            break;
        }
    }
    let field = |name: &str| Field::new(name, fields.get(name).map(|f| f.0));
    let required = |name: &str, expected: &str| -> Result<(Field, &str), SceneError> {
        match fields.get(name) {
            Some((line, v)) if !v.is_empty() => Ok((Field::new(name, Some(*line)), v.as_str())),
            Some((line, _)) => Err(err(
                Some(*line),
                name,
                format!("empty; expected {expected}"),
            )),
            None => Err(err(None, name, format!("missing; expected {expected}"))),
        }
    };
    // The first of several spellings that is present.
    let any_of = |names: &[&'static str]| {
        names.iter().find_map(|n| {
            fields
                .get(*n)
                .map(|(l, v)| (Field::new(n, Some(*l)), v.as_str()))
        })
    };
    let boolean = |name: &str| -> Result<Option<bool>, SceneError> {
        match fields.get(name) {
            None => Ok(None),
            Some((line, v)) => match v.to_ascii_lowercase().as_str() {
                "true" | "1" => Ok(Some(true)),
                "false" | "0" => Ok(Some(false)),
                _ => Err(err(
                    Some(*line),
                    name,
                    format!("`{v}`: expected True or False"),
                )),
            },
        }
    };

    if let Some((line, v)) = fields.get("ObjectType")
        && v != "Image"
    {
        return Err(err(
            Some(*line),
            "ObjectType",
            format!("`{v}`: lightprop reads `ObjectType = Image`"),
        ));
    }
    let (ndims_f, ndims) = required("NDims", "`NDims = 3`")?;
    if ndims != "3" {
        return Err(err(
            ndims_f.line,
            "NDims",
            format!("`{ndims}`: lightprop reads 3D grids: expected `NDims = 3`"),
        ));
    }
    let (sizes_f, sizes) = required("DimSize", "3 sizes, e.g. `DimSize = 64 64 32`")?;
    let sizes: Vec<i64> = parse_numbers(path, &sizes_f, sizes, 3, "integer sizes")?;
    let dims = positive_sizes(path, &sizes_f, &sizes)?;
    let (type_f, ty) = required("ElementType", "e.g. `ElementType = MET_USHORT`")?;
    let scalar = scalar_type(ty).map_err(|m| err(type_f.line, "ElementType", m))?;
    if let Some((line, v)) = fields.get("ElementNumberOfChannels")
        && v != "1"
    {
        return Err(err(
            Some(*line),
            "ElementNumberOfChannels",
            format!("`{v}`: lightprop reads scalar grids: expected 1"),
        ));
    }
    if boolean("BinaryData")? == Some(false) {
        return Err(err(
            field("BinaryData").line,
            "BinaryData",
            "`False` (text data) is not supported; expected `BinaryData = True`".into(),
        ));
    }
    let spacing = match any_of(&["ElementSpacing", "ElementSize"]) {
        Some((f, v)) => {
            let s: Vec<f64> = parse_numbers(path, &f, v, 3, "spacings")?;
            if let Some(axis) = s.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
                return Err(err(
                    f.line,
                    &f.name,
                    format!(
                        "axis {axis} has spacing {}; spacings must be finite and positive",
                        s[axis]
                    ),
                ));
            }
            DVec3::new(s[0], s[1], s[2])
        }
        None => DVec3::ONE,
    };
    let origin_f =
        any_of(&["Offset", "Position", "Origin"]).map_or(Field::new("Offset", None), |(f, _)| f);
    let spacing_f = any_of(&["ElementSpacing", "ElementSize"])
        .map_or(Field::new("ElementSpacing", None), |(f, _)| f);
    let origin = match any_of(&["Offset", "Position", "Origin"]) {
        Some((f, v)) => {
            let o: Vec<f64> = parse_numbers(path, &f, v, 3, "coordinates")?;
            DVec3::new(o[0], o[1], o[2])
        }
        None => DVec3::ZERO,
    };
    let mut directions = None;
    let spacing = match any_of(&["TransformMatrix", "Rotation", "Orientation"]) {
        Some((f, v)) => {
            let m: Vec<f64> = parse_numbers(path, &f, v, 9, "matrix entries")?;
            // Rows are the grid axes' unit directions; the spacing scales each.
            let scaled = [0, 1, 2].map(|i| {
                let s = [spacing.x, spacing.y, spacing.z][i];
                [m[3 * i] * s, m[3 * i + 1] * s, m[3 * i + 2] * s]
            });
            let (d, rotated) = axes(path, &f, scaled)?;
            directions = rotated;
            check_spacing(path, &f, d)?
        }
        None => spacing,
    };
    let msb = match boolean("BinaryDataByteOrderMSB")? {
        Some(b) => Some(b),
        None => boolean("ElementByteOrderMSB")?,
    };
    let endian = if msb == Some(true) {
        Endian::Big
    } else {
        Endian::Little
    };
    let compressed = boolean("CompressedData")? == Some(true);
    let compressed_size = match fields.get("CompressedDataSize") {
        Some((line, v)) => Some(v.parse::<usize>().map_err(|_| {
            err(
                Some(*line),
                "CompressedDataSize",
                format!("`{v}`: expected a byte count"),
            )
        })?),
        None => None,
    };
    let skip_f = field("HeaderSize");
    let byte_skip = match fields.get("HeaderSize") {
        Some((line, v)) => ByteSkip::parse(v, !compressed, "uncompressed data")
            .map_err(|m| err(Some(*line), "HeaderSize", m))?,
        None => ByteSkip::Bytes(0),
    };
    let (data_f, data) = required(
        "ElementDataFile",
        "`ElementDataFile = LOCAL` or a data file name, as the header's last line",
    )?;
    let piece = match data {
        "LOCAL" => Piece {
            path: path.to_path_buf(),
            start: data_start.unwrap_or(0),
            line_skip: 0,
            byte_skip,
            compressed_size,
        },
        "LIST" => {
            return Err(err(
                data_f.line,
                "ElementDataFile",
                "`LIST` is not supported; name one data file or use LOCAL".into(),
            ));
        }
        other => {
            let tokens: Vec<&str> = other.split_ascii_whitespace().collect();
            if tokens.len() >= 3 && tokens[0].contains('%') {
                return Err(err(
                    data_f.line,
                    "ElementDataFile",
                    format!(
                        "`{other}`: numbered file series are not supported; name one data file \
                         or use LOCAL"
                    ),
                ));
            }
            Piece {
                path: path.parent().unwrap_or(Path::new("")).join(other),
                start: 0,
                line_skip: 0,
                byte_skip,
                compressed_size,
            }
        }
    };
    Ok(Header {
        path: path.to_path_buf(),
        referrer: path.display().to_string(),
        dims,
        scalar,
        endian,
        spacing,
        origin,
        encoding: if compressed {
            Encoding::Zlib
        } else {
            Encoding::Raw
        },
        skip_decoded: false,
        pieces: vec![piece],
        sizes_field: sizes_f,
        type_field: type_f,
        encoding_field: field("CompressedData"),
        skip_field: skip_f,
        origin_field: origin_f,
        spacing_field: spacing_f,
        directions,
    })
}
