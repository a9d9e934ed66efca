//! Reading and writing tet meshes (Medit `.mesh`, Gmsh `.msh` v2/v4.1 ASCII, TetGen `.node`/`.ele`; gzip accepted)
//! and the `crossframe-field` and `crossframe-parameterization` JSON files.
//!
//! Every reader takes bytes (so the browser can use it) and names the line and the problem on error. Header counts
//! are checked against the bytes left in the file before anything is allocated.

mod field;
mod gmsh;
mod medit;
mod parameterization;
mod surface;
mod tetgen;
mod tokens;
mod vtk;

pub use field::{FieldEnergy, FieldFile, FIELD_FORMAT, FIELD_VERSION};
pub use gmsh::read_gmsh;
pub use medit::{read_medit, read_medit_mixed, write_medit, write_medit_mixed};
pub use parameterization::{ParameterizationFile, PARAMETERIZATION_FORMAT, PARAMETERIZATION_VERSION};
pub use surface::{read_obj, read_off, read_stl, read_surface_bytes, write_obj, MAX_SURFACE_TRIANGLES};
pub use tetgen::read_tetgen;
pub use vtk::{read_vtk, write_vtk};

use crate::geometry::mesh::MeshError;
use crate::geometry::RawTetMesh;
use std::io::Read;
use std::path::Path;
use thiserror::Error;

/// `text` safe to show: control characters other than newline and tab, and the bidirectional controls that can make a
/// file name read backwards (U+200E, U+200F, U+202A–U+202E, U+2066–U+2069), written as `\u{…}` escapes.
pub fn printable(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        let bidi = matches!(c, '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}');
        if bidi || (c.is_control() && c != '\n' && c != '\t') {
            out.push_str(&format!("\\u{{{:x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

/// JSON text without a leading byte order mark.
pub(crate) fn strip_json_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// Checks the `format` and `version` keys of a JSON file (`what`: its kind, for messages) before it is read in full:
/// the rest of the document is skipped without being built, so a wrong or hostile file costs no memory.
/// The `"format"` value of a JSON object's header, if it has a string one (without reading the rest into a tree).
pub fn json_format(text: &str) -> Option<String> {
    #[derive(serde::Deserialize)]
    struct Header {
        #[serde(default)]
        format: Option<serde_json::Value>,
    }
    let header: Header = serde_json::from_str(strip_json_bom(text)).ok()?;
    header.format.and_then(|f| f.as_str().map(str::to_string))
}

pub(crate) fn check_json_header(text: &str, format: &str, version: u32, what: &str) -> Result<(), ReadError> {
    let text = strip_json_bom(text);
    if !text.trim_start().starts_with('{') {
        return Err(ReadError::Format(format!("not a {what}: the file is not one JSON object")));
    }
    #[derive(serde::Deserialize)]
    struct Header {
        #[serde(default)]
        format: Option<serde_json::Value>,
        #[serde(default)]
        version: Option<serde_json::Value>,
    }
    let header: Header = serde_json::from_str(text).map_err(|e| {
        if e.is_data() {
            ReadError::Format(format!("not a {what}: the file is not one JSON object"))
        } else {
            ReadError::parse(e.line(), format!("not valid JSON: {e}"))
        }
    })?;
    match header.format.as_ref().and_then(|f| f.as_str()) {
        Some(f) if f == format => {}
        Some(other) => {
            return Err(ReadError::Format(format!("format is '{}', expected '{format}'", tokens::clip(other))))
        }
        None => return Err(ReadError::Format(format!("no \"format\": \"{format}\" key: not a {what}"))),
    }
    match header.version {
        None => Err(ReadError::Format("no \"version\" key".into())),
        Some(v) => match v.as_u64() {
            Some(n) if n == version as u64 => Ok(()),
            Some(n) => Err(ReadError::Format(format!("{what} version {n} is not supported ({version} is)"))),
            None => Err(ReadError::Format(format!(
                "\"version\" must be the whole number {version}, not {}",
                tokens::clip(&v.to_string())
            ))),
        },
    }
}

/// Largest decompressed size accepted from a `.gz` file (bytes): 2 GiB natively, 256 MiB in the browser (whose
/// wasm32 memory is 4 GiB at most).
#[cfg(not(target_arch = "wasm32"))]
pub const MAX_DECOMPRESSED_BYTES: u64 = 2 << 30;
#[cfg(target_arch = "wasm32")]
pub const MAX_DECOMPRESSED_BYTES: u64 = 256 << 20;

/// Largest input file read (bytes; checked against the file's size before reading and while reading, so that a
/// device or a pipe such as `/dev/zero` stops there too). Far above any mesh the solver accepts
/// ([`crate::geometry::mesh::MAX_TETS`] tets as ASCII Medit take a few hundred MB).
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// Why a file could not be read.
#[derive(Debug, Error)]
pub enum ReadError {
    #[error("line {line}: {message}")]
    Parse { line: usize, message: String },
    #[error("{0}")]
    Format(String),
    #[error("{path}: {message}")]
    File { path: String, message: String },
    #[error("invalid mesh: {0}")]
    Mesh(#[from] MeshError),
}

impl ReadError {
    pub(crate) fn parse(line: usize, message: impl Into<String>) -> ReadError {
        ReadError::Parse { line, message: message.into() }
    }
}

/// Mesh formats by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    Medit,
    Gmsh,
    TetGen,
    /// A surface (OBJ, STL, OFF): needs the tetrahedralizer.
    Surface,
}

/// Guesses the format from the file name (ignoring a trailing `.gz`) and, failing that, from the content.
pub fn detect_format(name: &str, bytes: &[u8]) -> Option<MeshFormat> {
    let lower = name.to_ascii_lowercase();
    let stem = lower.strip_suffix(".gz").unwrap_or(&lower);
    if stem.ends_with(".mesh") {
        return Some(MeshFormat::Medit);
    }
    if stem.ends_with(".msh") {
        return Some(MeshFormat::Gmsh);
    }
    if stem.ends_with(".node") || stem.ends_with(".ele") {
        return Some(MeshFormat::TetGen);
    }
    if stem.ends_with(".obj") || stem.ends_with(".stl") || stem.ends_with(".off") {
        return Some(MeshFormat::Surface);
    }
    let bytes = tokens::strip_bom(bytes);
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(256)]).to_ascii_lowercase();
    if head.trim_start().starts_with("$meshformat") {
        Some(MeshFormat::Gmsh)
    } else if head.contains("meshversionformatted") {
        Some(MeshFormat::Medit)
    } else {
        None
    }
}

/// Decompresses gzip data (detected by its magic bytes), up to [`MAX_DECOMPRESSED_BYTES`]; other data is returned
/// as is.
pub fn maybe_gunzip(bytes: &[u8]) -> Result<std::borrow::Cow<'_, [u8]>, ReadError> {
    if bytes.len() >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b {
        let mut out = Vec::new();
        let mut decoder = flate2::read::MultiGzDecoder::new(bytes).take(MAX_DECOMPRESSED_BYTES + 1);
        decoder.read_to_end(&mut out).map_err(|e| ReadError::Format(format!("corrupt gzip data: {e}")))?;
        if out.len() as u64 > MAX_DECOMPRESSED_BYTES {
            return Err(ReadError::Format(format!(
                "the decompressed file is larger than {} MiB",
                MAX_DECOMPRESSED_BYTES >> 20
            )));
        }
        Ok(std::borrow::Cow::Owned(out))
    } else {
        Ok(std::borrow::Cow::Borrowed(bytes))
    }
}

/// Reads a tet mesh from bytes, the format chosen by [`detect_format`]. TetGen needs two files: use
/// [`read_tetgen`] or [`read_tet_mesh_file`].
pub fn read_tet_mesh_bytes(name: &str, bytes: &[u8]) -> Result<RawTetMesh, ReadError> {
    let data = maybe_gunzip(bytes)?;
    match detect_format(name, &data) {
        Some(MeshFormat::Medit) => read_medit(&data),
        Some(MeshFormat::Gmsh) => read_gmsh(&data),
        Some(MeshFormat::TetGen) => Err(ReadError::Format(
            "a TetGen mesh is two files (.node and .ele): open it by path, not as one file".into(),
        )),
        Some(MeshFormat::Surface) => Err(ReadError::Format(format!(
            "{name} is a surface mesh, not a tet mesh: tetrahedralize it first (crossframe::tetrahedralize, or the \
             CLI, which does it for surface inputs)"
        ))),
        None => Err(ReadError::Format(format!(
            "cannot tell the format of {name}: expected .mesh (Medit), .msh (Gmsh) or .node/.ele (TetGen)"
        ))),
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>, ReadError> {
    read_file_capped(path, MAX_INPUT_BYTES)
}

/// The bytes of `path`, at most `cap` of them: a regular file larger than that is refused before reading, and any
/// other source (a device, a pipe) when it passes the cap.
pub fn read_file_capped(path: &Path, cap: u64) -> Result<Vec<u8>, ReadError> {
    let fail = |message: String| ReadError::File { path: path.display().to_string(), message };
    let too_big = || fail(format!("larger than the {} MB accepted", cap >> 20));
    let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
    let meta = file.metadata().map_err(|e| fail(e.to_string()))?;
    if meta.is_dir() {
        return Err(fail("is a folder".into()));
    }
    if meta.is_file() && meta.len() > cap {
        return Err(too_big());
    }
    let mut out = Vec::with_capacity(if meta.is_file() { meta.len() as usize } else { 0 });
    file.take(cap + 1).read_to_end(&mut out).map_err(|e| fail(e.to_string()))?;
    if out.len() as u64 > cap {
        return Err(too_big());
    }
    Ok(out)
}

/// Reads a tet mesh from a path (`.mesh`, `.msh`, optionally `.gz`; for TetGen the `.node` or `.ele` path or the
/// common stem).
pub fn read_tet_mesh_file(path: &Path) -> Result<RawTetMesh, ReadError> {
    let name = path.to_string_lossy().to_string();
    let lower = name.to_ascii_lowercase();
    let tetgen_stem = if lower.ends_with(".node") || lower.ends_with(".ele") {
        Some(path.with_extension(""))
    } else if path.extension().is_none() && path.with_extension("node").exists() {
        Some(path.to_path_buf())
    } else {
        None
    };
    if let Some(stem) = tetgen_stem {
        let node = read_file(&stem.with_extension("node"))?;
        let ele = read_file(&stem.with_extension("ele"))?;
        return read_tetgen(&node, &ele);
    }
    let bytes = read_file(path)?;
    read_tet_mesh_bytes(&name, &bytes).map_err(|e| match e {
        ReadError::Parse { line, message } => {
            ReadError::File { path: name.clone(), message: format!("line {line}: {message}") }
        }
        other => other,
    })
}
