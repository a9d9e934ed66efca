//! Share links: a scene (model, parameters, camera, layers) in a URL fragment, versioned, validated field by field
//! and bounded before and after decompression. Nothing in a link is ever evaluated: it is parsed into [`SharedScene`]
//! or refused with a message.
//!
//! Format (version 1): `v=1&model=NAME&tets=N&wa=X&iwa=X&solver=paper&cam=YAW,PITCH,DIST&clip=AXIS,AT&hide=LAYER,LAYER`
//! `&view=fig1…fig7&place=volume,N|plane,N|all` (and the parameterization's `glyphs=cubes&checker=1&grid=G`,
//! `hexdom=1`)
//! for a built-in model (`solver` only when not the default), or `…&name=FILE&data=BASE64URL` for an uploaded file,
//! whose bytes are zlib-compressed and base64url-encoded (no padding). Keys may come in any order; unknown keys are refused (a newer link in an older page says so).

use base64::Engine;
use std::io::Read;
use thiserror::Error;

/// The link format version written and read.
pub const SHARE_VERSION: u32 = 1;
/// Longest fragment accepted (characters), checked before anything is decoded.
pub const MAX_FRAGMENT_CHARS: usize = 1_500_000;
/// Largest decompressed upload accepted from a link (bytes), enforced while decompressing.
pub const MAX_SHARED_FILE_BYTES: usize = 32 << 20;
/// Solvers a link may name (`default`, or the paper's as `crossframe solve --solver paper` runs it).
pub const SOLVERS: [&str; 2] = ["default", "paper"];
/// The paper's figures a link may open as the view (`setView` on the page).
pub const VIEWS: [&str; 7] = ["fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "fig7"];
/// The largest glyph count a link's `place` may ask for (clamped to [`crate::viewer::placement::MAX_DRAWN_GLYPHS`]).
pub const LINK_MAX_GLYPHS: usize = 4000;
/// Layers a link may hide.
pub const LAYERS: [&str; 6] = ["surface", "glyphs", "lines", "crosses", "section", "descriptor"];

/// Why a link was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ShareError {
    #[error("the link is too long ({0} characters; at most {MAX_FRAGMENT_CHARS})")]
    TooLong(usize),
    #[error("the link has no version (v=…)")]
    NoVersion,
    #[error("the link is version {0}; this page reads version {SHARE_VERSION}")]
    Version(String),
    #[error("the link's '{key}' is invalid: {why}")]
    Field { key: String, why: String },
    #[error("the link has an unknown field '{0}'")]
    UnknownField(String),
    #[error("the link names no model")]
    NoModel,
    #[error("the shared file is larger than {} MiB once decompressed", MAX_SHARED_FILE_BYTES >> 20)]
    Bomb,
    #[error("the mesh is too large for a link ({0} characters compressed; at most {MAX_FRAGMENT_CHARS})")]
    MeshTooLarge(usize),
}

/// What a link's model is.
#[derive(Debug, Clone, PartialEq)]
pub enum SharedModel {
    Builtin(String),
    Upload { name: String, bytes: Vec<u8> },
}

/// A scene as carried by a link.
#[derive(Debug, Clone, PartialEq)]
pub struct SharedScene {
    pub model: SharedModel,
    /// Target tet count for surfaces.
    pub tets: Option<u32>,
    pub alignment_weight: Option<f64>,
    pub init_alignment_weight: Option<f64>,
    /// One of [`SOLVERS`]; `None` is the default.
    pub solver: Option<String>,
    /// Yaw and pitch (radians) and distance (in model radii).
    pub camera: Option<[f64; 3]>,
    pub hidden_layers: Vec<String>,
    /// Clipping plane: axis (0–2) and position as a fraction of the bounding box.
    pub clip: Option<(u8, f64)>,
    /// The glyph layer shows the parameterization's cubes (Fig. 1, second row) instead of frames at face nodes.
    pub cubes: bool,
    /// The parameterization's checkerboard is shown on the boundary and the section.
    pub checker: bool,
    /// The parameterization's grid spacing in mean edge lengths (`None`: the default, 2).
    pub grid: Option<f64>,
    /// The hex-dominant mesh of the converged field is shown (Fig. 7).
    pub hexdom: bool,
    /// One of [`VIEWS`]: the paper's figure the page shows (`None`: the page's own layers).
    pub view: Option<String>,
    /// Where frame glyphs go and how many ([`crate::viewer::placement::GlyphPlacement`]; `None`: the default).
    pub placement: Option<crate::viewer::placement::GlyphPlacement>,
}

fn field(key: &str, why: impl Into<String>) -> ShareError {
    ShareError::Field { key: key.into(), why: why.into() }
}

fn number(key: &str, value: &str, lo: f64, hi: f64) -> Result<f64, ShareError> {
    let v: f64 = value.parse().map_err(|_| field(key, "not a number"))?;
    if !(v >= lo && v <= hi) {
        return Err(field(key, format!("must be between {lo} and {hi}")));
    }
    Ok(v)
}

/// A weight: a number greater than 0 and at most `hi` (the solver refuses 0).
fn positive(key: &str, value: &str, hi: f64) -> Result<f64, ShareError> {
    let v = number(key, value, 0.0, hi)?;
    if !(v > 0.0) {
        return Err(field(key, "must be greater than 0"));
    }
    Ok(v)
}

/// `value` if it is one of [`SOLVERS`].
fn solver_name(value: &str) -> Result<String, ShareError> {
    if SOLVERS.contains(&value) {
        Ok(value.to_string())
    } else {
        Err(field("solver", format!("no solver '{}'", value.chars().take(20).collect::<String>())))
    }
}

/// A file name as shown to the user: at most 120 characters, no control characters or path separators.
fn clean_name(key: &str, value: &str) -> Result<String, ShareError> {
    let name = percent_decode(value).ok_or_else(|| field(key, "bad percent-encoding"))?;
    let bidi = |c: char| matches!(c, '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}');
    if name.is_empty()
        || name.chars().count() > 120
        || name.chars().any(|c| c.is_control() || bidi(c) || c == '/' || c == '\\')
    {
        return Err(field(key, "must be a plain file name of 1–120 characters"));
    }
    Ok(name)
}

fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

fn percent_encode(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// Decodes a fragment (with or without the leading `#`).
pub fn decode_share_fragment(fragment: &str) -> Result<SharedScene, ShareError> {
    let fragment = fragment.strip_prefix('#').unwrap_or(fragment);
    if fragment.len() > MAX_FRAGMENT_CHARS {
        return Err(ShareError::TooLong(fragment.len()));
    }
    let mut version = None;
    let mut builtin = None;
    let mut name = None;
    let mut data = None;
    let mut scene = SharedScene {
        model: SharedModel::Builtin(String::new()),
        tets: None,
        alignment_weight: None,
        init_alignment_weight: None,
        solver: None,
        camera: None,
        hidden_layers: Vec::new(),
        clip: None,
        cubes: false,
        checker: false,
        grid: None,
        hexdom: false,
        view: None,
        placement: None,
    };
    let mut seen: Vec<&str> = Vec::new();
    for pair in fragment.split('&').filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').ok_or_else(|| field(pair.get(..20).unwrap_or(pair), "no value"))?;
        if seen.contains(&key) {
            return Err(field(key, "appears twice"));
        }
        seen.push(key);
        match key {
            "v" => version = Some(value),
            "model" => {
                let n = percent_decode(value).ok_or_else(|| field(key, "bad percent-encoding"))?;
                if n.is_empty() || n.len() > 40 || !n.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
                    return Err(field(key, "not a model name"));
                }
                builtin = Some(n);
            }
            "name" => name = Some(clean_name(key, value)?),
            "data" => data = Some(value),
            "tets" => {
                scene.tets = Some(number(key, value, 1.0, crate::geometry::mesh::MAX_TETS as f64)?.round() as u32)
            }
            "wa" => scene.alignment_weight = Some(positive(key, value, 1e12)?),
            "iwa" => scene.init_alignment_weight = Some(positive(key, value, 1e12)?),
            "solver" => scene.solver = Some(solver_name(value)?),
            "cam" => {
                let parts: Vec<&str> = value.split(',').collect();
                if parts.len() != 3 {
                    return Err(field(key, "needs three numbers"));
                }
                scene.camera = Some([
                    number(key, parts[0], -1e3, 1e3)?,
                    number(key, parts[1], -1.6, 1.6)?,
                    number(key, parts[2], 0.01, 100.0)?,
                ]);
            }
            "clip" => {
                let (axis, at) = value.split_once(',').ok_or_else(|| field(key, "needs an axis and a position"))?;
                let axis = number(key, axis, 0.0, 2.0)?;
                if axis.fract() != 0.0 {
                    return Err(field(key, "the axis is 0, 1 or 2"));
                }
                scene.clip = Some((axis as u8, number(key, at, 0.0, 1.0)?));
            }
            "hide" => {
                for layer in value.split(',').filter(|l| !l.is_empty()) {
                    if !LAYERS.contains(&layer) {
                        return Err(field(key, format!("no layer '{}'", layer.get(..20).unwrap_or(layer))));
                    }
                    scene.hidden_layers.push(layer.to_string());
                }
            }
            "checker" => {
                scene.checker = match value {
                    "1" => true,
                    "0" => false,
                    _ => return Err(field(key, "is 0 or 1")),
                }
            }
            "grid" => scene.grid = Some(number(key, value, 0.25, 16.0)?),
            "hexdom" => {
                scene.hexdom = match value {
                    "1" => true,
                    "0" => false,
                    _ => return Err(field(key, "is 0 or 1")),
                }
            }
            "glyphs" => {
                scene.cubes = match value {
                    "cubes" => true,
                    "frames" => false,
                    _ => return Err(field(key, "is 'frames' or 'cubes'")),
                }
            }
            "view" => {
                if !VIEWS.contains(&value) {
                    return Err(field(
                        key,
                        format!("no view '{}' (fig1 … fig7)", value.chars().take(20).collect::<String>()),
                    ));
                }
                scene.view = Some(value.to_string());
            }
            "place" => {
                use crate::viewer::placement::{GlyphPlacement, MIN_GLYPHS};
                let placement = match value.split_once(',') {
                    None if value == "all" => GlyphPlacement::All,
                    Some((name @ ("volume" | "plane"), count)) => {
                        // Up to the cap links were written with; above today's drawing cap the count is clamped to it.
                        let count = number(key, count, MIN_GLYPHS as f64, LINK_MAX_GLYPHS as f64)?;
                        if count.fract() != 0.0 {
                            return Err(field(key, "the count is a whole number"));
                        }
                        GlyphPlacement::from_name(name, count as usize).ok_or_else(|| field(key, "no placement"))?
                    }
                    _ => return Err(field(key, "is volume,N or plane,N or all")),
                };
                scene.placement = Some(placement);
            }
            other => return Err(ShareError::UnknownField(other.chars().take(20).collect())),
        }
    }
    match version {
        None => return Err(ShareError::NoVersion),
        Some(v) if v != SHARE_VERSION.to_string() => return Err(ShareError::Version(v.chars().take(10).collect())),
        _ => {}
    }
    scene.model = match (builtin, name, data) {
        (Some(b), None, None) => SharedModel::Builtin(b),
        (None, Some(name), Some(data)) => {
            let compressed = base64::engine::general_purpose::URL_SAFE_NO_PAD
                .decode(data)
                .map_err(|e| field("data", format!("not base64url ({e})")))?;
            let mut bytes = Vec::new();
            flate2::read::ZlibDecoder::new(&compressed[..])
                .take(MAX_SHARED_FILE_BYTES as u64 + 1)
                .read_to_end(&mut bytes)
                .map_err(|e| field("data", format!("corrupt compressed data ({e})")))?;
            if bytes.len() > MAX_SHARED_FILE_BYTES {
                return Err(ShareError::Bomb);
            }
            SharedModel::Upload { name, bytes }
        }
        (None, None, None) => return Err(ShareError::NoModel),
        _ => return Err(field("model", "give either model=… or name=… with data=…")),
    };
    Ok(scene)
}

/// Encodes a scene as a fragment (without `#`); refuses an upload whose link would be too long.
pub fn encode_share_fragment(scene: &SharedScene) -> Result<String, ShareError> {
    let mut parts = vec![format!("v={SHARE_VERSION}")];
    match &scene.model {
        SharedModel::Builtin(name) => parts.push(format!("model={}", percent_encode(name))),
        SharedModel::Upload { name, bytes } => {
            use std::io::Write;
            let mut encoder = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
            encoder.write_all(bytes).map_err(|e| field("data", e.to_string()))?;
            let compressed = encoder.finish().map_err(|e| field("data", e.to_string()))?;
            let data = base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(compressed);
            if data.len() > MAX_FRAGMENT_CHARS - 1000 {
                return Err(ShareError::MeshTooLarge(data.len()));
            }
            parts.push(format!("name={}", percent_encode(name)));
            parts.push(format!("data={data}"));
        }
    }
    if let Some(t) = scene.tets {
        parts.push(format!("tets={t}"));
    }
    if let Some(w) = scene.alignment_weight {
        parts.push(format!("wa={w}"));
    }
    if let Some(w) = scene.init_alignment_weight {
        parts.push(format!("iwa={w}"));
    }
    if let Some(solver) = &scene.solver {
        parts.push(format!("solver={}", solver_name(solver)?));
    }
    if let Some([y, p, d]) = scene.camera {
        parts.push(format!("cam={y:.4},{p:.4},{d:.4}"));
    }
    if let Some((axis, at)) = scene.clip {
        parts.push(format!("clip={axis},{at}"));
    }
    if !scene.hidden_layers.is_empty() {
        parts.push(format!("hide={}", scene.hidden_layers.join(",")));
    }
    if scene.cubes {
        parts.push("glyphs=cubes".into());
    }
    if scene.checker {
        parts.push("checker=1".into());
    }
    if let Some(g) = scene.grid {
        parts.push(format!("grid={g}"));
    }
    if scene.hexdom {
        parts.push("hexdom=1".into());
    }
    if let Some(view) = &scene.view {
        if !VIEWS.contains(&view.as_str()) {
            return Err(field("view", format!("no view '{}'", view.chars().take(20).collect::<String>())));
        }
        parts.push(format!("view={view}"));
    }
    match scene.placement {
        Some(crate::viewer::placement::GlyphPlacement::Volume { count }) => parts.push(format!("place=volume,{count}")),
        Some(crate::viewer::placement::GlyphPlacement::Plane { count }) => parts.push(format!("place=plane,{count}")),
        Some(crate::viewer::placement::GlyphPlacement::All) => parts.push("place=all".into()),
        None => {}
    }
    Ok(parts.join("&"))
}
