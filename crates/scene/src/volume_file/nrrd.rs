//! NRRD headers, format versions 1 to 5: `field: value` lines after the `NRRD000X` magic,
//! `#` comments and `key:=value` pairs (ignored), ending at a blank line after which attached
//! data starts, or at the end of a detached `.nhdr` whose `data file` names the data.
use super::{
    ByteSkip, Encoding, Endian, Field, Header, Piece, ScalarType, axes, check_spacing,
    header_lines, parse_numbers, positive_sizes,
};
use crate::error::SceneError;
use glam::DVec3;
use std::collections::HashMap;
use std::path::Path;

/// Fields lightprop reads no meaning from; they are accepted and ignored.
const IGNORED: &[&str] = &[
    "content",
    "kinds",
    "labels",
    "units",
    "space units",
    "min",
    "max",
    "old min",
    "oldmin",
    "old max",
    "oldmax",
    "centers",
    "centerings",
    "thicknesses",
    "axis mins",
    "axismins",
    "axis maxs",
    "axismaxs",
    "measurement frame",
    "sample units",
    "sampleunits",
    "number",
    "block size",
    "blocksize",
];

/// The spelling a field is looked up by (NRRD accepts a few without spaces).
fn canonical(name: &str) -> String {
    let n = name.trim().to_ascii_lowercase();
    match n.as_str() {
        "datafile" => "data file".into(),
        "byteskip" => "byte skip".into(),
        "lineskip" => "line skip".into(),
        "spacedirections" => "space directions".into(),
        "spaceorigin" => "space origin".into(),
        "spacedimension" => "space dimension".into(),
        _ => n,
    }
}

fn scalar_type(name: &str) -> Result<ScalarType, String> {
    let t = name.trim().to_ascii_lowercase();
    Ok(match t.as_str() {
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => ScalarType::U8,
        "signed char" | "int8" | "int8_t" => ScalarType::I8,
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => {
            ScalarType::U16
        }
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            ScalarType::I16
        }
        "uint" | "unsigned int" | "uint32" | "uint32_t" => ScalarType::U32,
        "int" | "signed int" | "int32" | "int32_t" => ScalarType::I32,
        "float" => ScalarType::F32,
        "double" => ScalarType::F64,
        "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t"
        | "ulonglong"
        | "unsigned long long"
        | "unsigned long long int"
        | "uint64"
        | "uint64_t"
        | "block" => {
            return Err(format!(
                "type `{name}` is not supported; lightprop reads 8-, 16- and 32-bit integers, \
                 float and double"
            ));
        }
        _ => {
            return Err(format!(
                "unknown type `{name}`; expected one of uchar, signed char, ushort, short, uint, \
                 int, float, double (or uint8, int8, uint16, int16, uint32, int32)"
            ));
        }
    })
}

/// `(a,b,c)` vectors and `none` entries of `space directions`.
fn directions(value: &str) -> Option<Vec<Option<Vec<f64>>>> {
    let mut out = Vec::new();
    let mut rest = value.trim();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("none") {
            out.push(None);
            rest = r.trim_start();
        } else if rest.starts_with('(') {
            let close = rest.find(')')?;
            let v = rest[1..close]
                .split(',')
                .map(|t| t.trim().parse::<f64>().ok())
                .collect::<Option<Vec<f64>>>()?;
            out.push(Some(v));
            rest = rest[close + 1..].trim_start();
        } else {
            return None;
        }
    }
    Some(out)
}

fn vector3(value: &str) -> Option<DVec3> {
    match directions(value)?.as_slice() {
        [Some(v)] if v.len() == 3 => Some(DVec3::new(v[0], v[1], v[2])),
        _ => None,
    }
}

/// Parse a NRRD header (and find attached data) from a file's bytes.
pub(crate) fn parse(path: &Path, bytes: &[u8]) -> Result<Header, SceneError> {
    let err = |line: Option<usize>, field: &str, message: String| {
        SceneError::volume_file(path, line, field, message)
    };
    let mut fields: HashMap<String, (usize, String)> = HashMap::new();
    let mut list: Option<Vec<String>> = None;
    let mut data_start = None;
    for (line_no, raw, next) in header_lines(bytes) {
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        if raw.is_empty() {
            data_start = Some(next);
            break;
        }
        let text = std::str::from_utf8(raw).map_err(|_| {
            err(
                Some(line_no),
                "header",
                "this line is not text: the header must end with a blank line before attached \
                 data"
                    .into(),
            )
        })?;
        if line_no == 1 {
            let version = text
                .strip_prefix("NRRD000")
                .and_then(|v| v.parse::<u8>().ok());
            if !matches!(version, Some(1..=5)) {
                let shown: String = text.chars().take(24).collect();
                return Err(err(
                    Some(1),
                    "magic",
                    format!("found `{shown}`; a NRRD file starts with `NRRD0001` to `NRRD0005`"),
                ));
            }
            continue;
        }
        if text.starts_with('#') {
            continue;
        }
        if let Some(files) = &mut list {
            files.push(text.trim().to_string());
            continue;
        }
        let kv = text.find(":=");
        let field = text.find(": ");
        if let Some(k) = kv
            && field.is_none_or(|f| k < f)
        {
            continue;
        }
        let (name, value) = match field {
            Some(f) => (&text[..f], text[f + 2..].trim()),
            None if text.ends_with(':') => (&text[..text.len() - 1], ""),
            None => {
                return Err(err(
                    Some(line_no),
                    "header",
                    format!("`{text}`: expected `field: value`, `key:=value` or a `#` comment"),
                ));
            }
        };
        let name = canonical(name);
        if let Some((first, _)) = fields.get(&name) {
            return Err(err(
                Some(line_no),
                &name,
                format!("given twice (first on line {first}); keep one"),
            ));
        }
        if name == "data file" && value.split_ascii_whitespace().next() == Some("LIST") {
            list = Some(Vec::new());
        }
        fields.insert(name, (line_no, value.to_string()));
    }
    for (name, (line, _)) in &fields {
        let known = [
            "dimension",
            "type",
            "sizes",
            "encoding",
            "endian",
            "spacings",
            "space directions",
            "space origin",
            "space",
            "space dimension",
            "data file",
            "byte skip",
            "line skip",
        ];
        if !known.contains(&name.as_str()) && !IGNORED.contains(&name.as_str()) {
            return Err(err(
                Some(*line),
                name,
                "unknown NRRD field (check its spelling)".into(),
            ));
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

    let (dim_f, dim) = required("dimension", "`dimension: 3`")?;
    let dimension: usize = match dim.parse() {
        Ok(d @ (3 | 4)) => d,
        _ => {
            return Err(err(
                dim_f.line,
                "dimension",
                format!(
                    "`{dim}`: lightprop reads 3D scalar grids: expected `dimension: 3` (or 4 \
                     with a leading axis of size 1)"
                ),
            ));
        }
    };
    let (type_f, ty) = required("type", "e.g. `type: unsigned short`")?;
    let scalar = scalar_type(ty).map_err(|m| err(type_f.line, "type", m))?;
    let (sizes_f, sizes) = required(
        "sizes",
        &format!("{dimension} sizes, e.g. `sizes: 64 64 32`"),
    )?;
    let mut sizes: Vec<i64> = parse_numbers(path, &sizes_f, sizes, dimension, "integer sizes")?;
    // A 4D grid whose first axis has one sample is a 3D grid.
    let lead = dimension == 4;
    if lead {
        if sizes[0] != 1 {
            return Err(err(
                dim_f.line,
                "dimension",
                format!(
                    "4 axes, the first of size {}: lightprop reads scalar 3D grids (4D is only \
                     accepted with a leading axis of size 1)",
                    sizes[0]
                ),
            ));
        }
        sizes.remove(0);
    }
    let dims = positive_sizes(path, &sizes_f, &sizes)?;
    let (enc_f, enc) = required("encoding", "`encoding: raw`, `gzip` or `ascii`")?;
    let encoding = match enc.to_ascii_lowercase().as_str() {
        "raw" => Encoding::Raw,
        "gzip" | "gz" => Encoding::Gzip,
        "ascii" | "text" | "txt" => Encoding::Ascii,
        other => {
            return Err(err(
                enc_f.line,
                "encoding",
                format!(
                    "encoding `{other}` is not supported; expected raw, gzip (or gz) or ascii \
                     (or text, txt)"
                ),
            ));
        }
    };
    let endian = if scalar.size() > 1 && encoding != Encoding::Ascii {
        let (f, e) = required("endian", "`endian: little` or `endian: big`")?;
        match e.to_ascii_lowercase().as_str() {
            "little" => Endian::Little,
            "big" => Endian::Big,
            _ => {
                return Err(err(
                    f.line,
                    "endian",
                    format!("`{e}`: expected `little` or `big`"),
                ));
            }
        }
    } else {
        Endian::Little
    };
    if let Some((line, v)) = fields.get("space dimension")
        && v.trim() != "3"
    {
        return Err(err(
            Some(*line),
            "space dimension",
            format!("`{v}`: lightprop places volumes in 3D space: expected 3"),
        ));
    }
    let mut rotation = None;
    let spacing = match (fields.get("space directions"), fields.get("spacings")) {
        (Some(_), Some(_)) => {
            return Err(err(
                field("spacings").line,
                "spacings",
                "given with `space directions`; give one of them".into(),
            ));
        }
        (Some((line, v)), None) => {
            let f = Field::new("space directions", Some(*line));
            let bad = |m: String| err(Some(*line), "space directions", m);
            let mut dirs = directions(v)
                .filter(|d| d.len() == dimension)
                .ok_or_else(|| {
                    bad(format!(
                        "`{v}`: expected {dimension} entries, each `(x,y,z)` or `none`"
                    ))
                })?;
            if lead {
                if dirs[0].is_some() {
                    return Err(bad(
                        "the leading size-1 axis must have direction `none`".into()
                    ));
                }
                dirs.remove(0);
            }
            let mut m = [[0.0; 3]; 3];
            for (axis, d) in dirs.iter().enumerate() {
                match d {
                    Some(d) if d.len() == 3 => m[axis] = [d[0], d[1], d[2]],
                    Some(d) => {
                        return Err(bad(format!(
                            "axis {axis} has {} components; expected 3 (a 3D space)",
                            d.len()
                        )));
                    }
                    None => {
                        return Err(bad(format!(
                            "axis {axis} is `none`; every one of the three grid axes needs a \
                             direction"
                        )));
                    }
                }
            }
            let (spacing, rotated) = axes(path, &f, m)?;
            rotation = rotated;
            spacing
        }
        (None, Some((line, v))) => {
            let f = Field::new("spacings", Some(*line));
            let mut s: Vec<f64> = parse_numbers(path, &f, v, dimension, "spacings")?;
            if lead {
                s.remove(0);
            }
            if let Some(axis) = s.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
                return Err(err(
                    Some(*line),
                    "spacings",
                    format!(
                        "axis {axis} has spacing {}; spacings must be finite and positive",
                        s[axis]
                    ),
                ));
            }
            DVec3::new(s[0], s[1], s[2])
        }
        (None, None) => DVec3::ONE,
    };
    let spacing = check_spacing(path, &field("spacings"), spacing)?;
    let origin = match fields.get("space origin") {
        Some((line, v)) => vector3(v).ok_or_else(|| {
            err(
                Some(*line),
                "space origin",
                format!("`{v}`: expected `(x,y,z)`"),
            )
        })?,
        None => DVec3::ZERO,
    };
    let line_skip = match fields.get("line skip") {
        Some((line, v)) => v.parse::<usize>().map_err(|_| {
            err(
                Some(*line),
                "line skip",
                format!("`{v}`: expected a non-negative integer"),
            )
        })?,
        None => 0,
    };
    let byte_skip = match fields.get("byte skip") {
        Some((line, v)) => ByteSkip::parse(v, encoding == Encoding::Raw, "`encoding: raw`")
            .map_err(|m| err(Some(*line), "byte skip", m))?,
        None => ByteSkip::Bytes(0),
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let piece = |p: &str| Piece {
        path: dir.join(p),
        start: 0,
        line_skip,
        byte_skip,
        compressed_size: None,
    };
    let pieces = match (fields.get("data file"), list) {
        (Some((line, _)), Some(files)) => {
            if files.is_empty() {
                return Err(err(
                    Some(*line),
                    "data file",
                    "`LIST` must be followed by one data file name per line".into(),
                ));
            }
            let n = dims.z as usize;
            if !n.is_multiple_of(files.len()) {
                return Err(err(
                    Some(*line),
                    "data file",
                    format!(
                        "{} files listed; the {n} slices must split evenly between them",
                        files.len()
                    ),
                ));
            }
            files.iter().map(|f| piece(f)).collect()
        }
        (Some((line, v)), None) => {
            let tokens: Vec<&str> = v.split_ascii_whitespace().collect();
            if tokens.len() >= 4 && tokens[0].contains('%') {
                return Err(err(
                    Some(*line),
                    "data file",
                    format!(
                        "`{v}`: the `<format> <min> <max> <step>` form is not supported; name \
                         one file or list them with `data file: LIST`"
                    ),
                ));
            }
            vec![piece(v)]
        }
        (None, _) => match data_start {
            Some(start) => vec![Piece {
                path: path.to_path_buf(),
                start,
                ..piece("")
            }],
            None if bytes.len() as u64 >= super::HEADER_CAP => {
                return Err(err(
                    None,
                    "header",
                    format!(
                        "no blank line ends the header in its first {}: a NRRD header ends \
                         with an empty line before attached data",
                        lightprop_io::human_bytes(super::HEADER_CAP)
                    ),
                ));
            }
            None => {
                return Err(err(
                    None,
                    "data file",
                    "missing, and no data follows the header: attached data starts after the \
                     first blank line; a detached header (.nhdr) names its data with \
                     `data file: <name>`"
                        .into(),
                ));
            }
        },
    };
    Ok(Header {
        path: path.to_path_buf(),
        referrer: path.display().to_string(),
        dims,
        scalar,
        endian,
        spacing,
        origin,
        encoding,
        skip_decoded: encoding == Encoding::Gzip,
        pieces,
        sizes_field: sizes_f,
        type_field: type_f,
        encoding_field: enc_f,
        skip_field: field("byte skip"),
        origin_field: field("space origin"),
        spacing_field: if fields.contains_key("space directions") {
            field("space directions")
        } else {
            field("spacings")
        },
        directions: rotation,
    })
}
