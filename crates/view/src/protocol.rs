//! The messages the page sends, as JSON text, and their validation.
//!
//! Everything from a socket is hostile until checked: serde refuses wrong types, unknown
//! fields and unknown methods; [`ClientMessage::parse`] then checks sizes and ranges, so the
//! render thread only ever sees values it can use. A refused message gets one error reply
//! and changes nothing.

use serde::Deserialize;

/// Longest text message read at all (a camera or settings message is a few hundred bytes).
pub const MAX_MESSAGE_BYTES: usize = 16 * 1024;
/// Image sides the viewer renders.
pub const MIN_SIZE: u32 = 16;
pub const MAX_SIZE: u32 = 4096;
/// Samples per pixel a progressive render accumulates before it stops.
pub const MAX_SPP: u32 = 1 << 16;
/// Ray segments from the eye.
pub const MAX_DEPTH: u32 = 64;
/// Exposure in stops, either way.
pub const MAX_EXPOSURE: f32 = 24.0;
/// Camera coordinates beyond this are refused (they only make NaNs further down).
pub const MAX_COORDINATE: f32 = 1e7;
/// Opacity control points of an edited transfer function.
pub const MAX_TRANSFER_POINTS: usize = 256;
/// Radiosity: rounds of adaptive subdivision (each solves again; a round of the Cornell box
/// takes seconds).
pub const MAX_REFINE: u32 = 3;
/// Radiosity: snapshots of the solution kept along the solve (see [`crate::radiosity`]).
pub const MAX_STEP: u32 = 64;
/// Raster: deepest level of the object hierarchy whose cells can be drawn.
pub const MAX_CELL_DEPTH: u32 = 32;

/// Every rendering method the viewer drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Raycast,
    Whitted,
    Path,
    /// Bidirectional path tracing (`prism render --method bdpt`).
    Bdpt,
    /// Stochastic progressive photon mapping (`prism render --method sppm`).
    Sppm,
    Raster,
    Bsp,
    /// Solved once by progressive radiosity, then the coloured mesh rasterized.
    Radiosity,
    /// False colour: BVH boxes each pixel's primary ray tested (see [`crate::cost`]).
    Cost,
    /// Volumes: ray casting with compositing and shading.
    Dvr,
    /// Volumes: maximum intensity projection.
    Mip,
    ShearWarp,
    Splat,
    SlicesAxis,
    SlicesView,
    /// Volumes: the marching-cubes isosurface at the `iso` level, rasterized.
    Iso,
}

impl Method {
    /// The methods of scenes and meshes.
    pub const SURFACE: [Method; 9] = [
        Method::Raycast,
        Method::Whitted,
        Method::Path,
        Method::Bdpt,
        Method::Sppm,
        Method::Raster,
        Method::Bsp,
        Method::Radiosity,
        Method::Cost,
    ];
    /// The methods of volumes.
    pub const VOLUME: [Method; 7] = [
        Method::Dvr,
        Method::Mip,
        Method::ShearWarp,
        Method::Splat,
        Method::SlicesAxis,
        Method::SlicesView,
        Method::Iso,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Raycast => "raycast",
            Method::Whitted => "whitted",
            Method::Path => "path",
            Method::Bdpt => "bdpt",
            Method::Sppm => "sppm",
            Method::Raster => "raster",
            Method::Bsp => "bsp",
            Method::Radiosity => "radiosity",
            Method::Cost => "cost",
            Method::Dvr => "dvr",
            Method::Mip => "mip",
            Method::ShearWarp => "shear_warp",
            Method::Splat => "splat",
            Method::SlicesAxis => "slices_axis",
            Method::SlicesView => "slices_view",
            Method::Iso => "iso",
        }
    }

    /// The ray tracers accumulate passes; the rasterizers draw a frame and stop.
    pub fn progressive(self) -> bool {
        matches!(self, Method::Raycast | Method::Whitted | Method::Path | Method::Bdpt | Method::Sppm)
    }
}

/// How frames are compressed for the socket.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    Jpeg,
    Png,
}

/// The structure whose cells the `cost` view draws.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CellStructure {
    /// The triangle BVH the cost view traverses.
    #[default]
    Bvh,
    /// A SAH kd-tree over the same triangles (`prism-accel`'s, as `--accel kdtree` builds).
    Kdtree,
    /// An octree over them (`--accel octree`'s defaults).
    Octree,
    /// A uniform grid over them (`--accel grid`'s density): its occupied cells, grouped by
    /// halving the grid to the depth chosen.
    Grid,
    /// The polygon-aligned BSP tree the `bsp` method paints with: its splitting planes,
    /// each clipped to the cell it splits.
    Bsp,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ToneCurve {
    Clamp,
    Reinhard,
    Filmic,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShadingMode {
    Flat,
    Gouraud,
    Phong,
}

/// The rasterizer's culling stages, each on or off (backface culling in object space).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct CullStages {
    #[serde(default)]
    pub pvs: bool,
    #[serde(default)]
    pub portals: bool,
    #[serde(default)]
    pub frustum: bool,
    #[serde(default)]
    pub detail: bool,
    #[serde(default)]
    pub hzb: bool,
    #[serde(default)]
    pub backface: bool,
}

impl CullStages {
    /// `prism render --cull conservative`: every stage that never changes the image.
    pub fn conservative() -> CullStages {
        CullStages { pvs: false, portals: true, frustum: true, detail: false, hzb: true, backface: true }
    }
}

/// A camera as eye, target and up in world space (the page orbits about the target).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, serde::Serialize)]
pub struct CameraPose {
    pub eye: [f32; 3],
    pub target: [f32; 3],
    pub up: [f32; 3],
}

/// A change of settings; absent fields stay as they are.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingsChange {
    pub method: Option<Method>,
    pub spp: Option<u32>,
    pub max_depth: Option<u32>,
    pub exposure: Option<f32>,
    pub tonemap: Option<ToneCurve>,
    pub cull: Option<CullStages>,
    pub shading: Option<ShadingMode>,
    pub format: Option<Format>,
    pub quality: Option<u8>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// Raster: show the god camera's view of what the main camera culled.
    pub god: Option<bool>,
    /// Raster: draw the object hierarchy's cells at this depth (0: none; 1: the root).
    pub cells: Option<u32>,
    /// `cost`: which structure's cells `cells` draws (default the BVH).
    pub structure: Option<CellStructure>,
    /// Volumes: the isosurface level of the `iso` method (in the volume's values).
    pub iso: Option<f32>,
    /// Volumes: the box kept, per axis the share of the grid from its first sample (0) to its
    /// last (1): `[x0, x1, y0, y1, z0, z1]`.
    pub clip: Option<[f32; 6]>,
    /// Radiosity: patches and elements drawn as a wireframe over the solution.
    pub wireframe: Option<bool>,
    /// Radiosity: rounds of adaptive subdivision (0 to [`MAX_REFINE`]); a change solves again.
    pub refine: Option<u32>,
    /// Radiosity: the longest patch edge in scene units (0: the scene's default, an eighth
    /// of its longest surface edge); a change solves again.
    pub patch_size: Option<f32>,
    /// Radiosity: the longest element edge (0: a quarter of the patch size).
    pub element_size: Option<f32>,
    /// Radiosity: 0 shows the solution, k the k-th snapshot taken along the solve.
    pub step: Option<u32>,
}

/// What a page may say.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClientMessage {
    /// Look from here; `interactive` while the user is still dragging or flying (a
    /// progressive method then shows a cheap preview).
    Camera {
        eye: [f32; 3],
        target: [f32; 3],
        up: [f32; 3],
        #[serde(default)]
        interactive: bool,
    },
    Settings(SettingsChange),
    /// Volumes: the transfer function's opacity as (value, opacity) points and/or its
    /// colours as (value, r, g, b) points (linear, 0 to 1); what is not sent stays.
    /// `interactive` while the user still drags a point (as for cameras: a frame then in
    /// flight finishes; one for a function the user stopped at is abandoned for the next).
    Transfer {
        #[serde(default)]
        opacity: Option<Vec<[f32; 2]>>,
        #[serde(default)]
        colors: Option<Vec<[f32; 4]>>,
        #[serde(default)]
        interactive: bool,
    },
    /// Back to the scene's own camera.
    ResetCamera,
    /// Send this client the current image (PNG or EXR), the camera as a scene snippet, or
    /// the transfer function as a `--tf` file.
    Save {
        #[serde(default)]
        what: SaveKind,
    },
}

/// What a save message asks for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SaveKind {
    #[default]
    Png,
    Exr,
    Camera,
    Transfer,
}

impl ClientMessage {
    /// Parse and check one text message: `Err` is the one-line reply to send.
    pub fn parse(text: &str) -> Result<ClientMessage, String> {
        if text.len() > MAX_MESSAGE_BYTES {
            return Err(format!("message of {} bytes refused (at most {MAX_MESSAGE_BYTES})", text.len()));
        }
        let msg: ClientMessage =
            serde_json::from_str(text).map_err(|e| format!("bad message: {}", one_line(&e.to_string())))?;
        msg.validate()?;
        Ok(msg)
    }

    fn validate(&self) -> Result<(), String> {
        match self {
            ClientMessage::Camera { eye, target, up, .. } => {
                validate_pose(&CameraPose { eye: *eye, target: *target, up: *up })
            }
            ClientMessage::Settings(s) => validate_settings(s),
            ClientMessage::Transfer { opacity, colors, .. } => {
                if opacity.is_none() && colors.is_none() {
                    return Err("transfer: give opacity points, colour points or both".into());
                }
                if let Some(o) = opacity {
                    validate_opacity(o)?;
                }
                match colors {
                    Some(c) => validate_colors(c),
                    None => Ok(()),
                }
            }
            ClientMessage::ResetCamera | ClientMessage::Save { .. } => Ok(()),
        }
    }
}

/// A usable camera: finite, not absurdly far, looking somewhere, up not along the view.
pub fn validate_pose(p: &CameraPose) -> Result<(), String> {
    for (name, v) in [("eye", p.eye), ("target", p.target), ("up", p.up)] {
        if v.iter().any(|c| !c.is_finite() || c.abs() > MAX_COORDINATE) {
            return Err(format!(
                "camera {name} {v:?}: coordinates must be finite and within {MAX_COORDINATE}"
            ));
        }
    }
    let eye = glam::Vec3::from(p.eye);
    let dir = glam::Vec3::from(p.target) - eye;
    let up = glam::Vec3::from(p.up);
    if dir.length() < 1e-6 * eye.length().max(1.0) {
        return Err("camera eye and target are the same point".into());
    }
    if up.length() < 1e-12 || dir.normalize().cross(up.normalize()).length() < 1e-4 {
        return Err("camera up must not be zero or along the view direction".into());
    }
    Ok(())
}

fn validate_opacity(points: &[[f32; 2]]) -> Result<(), String> {
    if points.is_empty() || points.len() > MAX_TRANSFER_POINTS {
        return Err(format!("transfer: 1 to {MAX_TRANSFER_POINTS} opacity points, not {}", points.len()));
    }
    for &[v, a] in points {
        if !(v.is_finite() && v.abs() <= MAX_COORDINATE) {
            return Err(format!("transfer: value {v} must be finite and within {MAX_COORDINATE}"));
        }
        if !(0.0..=1.0).contains(&a) {
            return Err(format!("transfer: opacity {a} at value {v} must be within 0 to 1"));
        }
    }
    Ok(())
}

fn validate_colors(points: &[[f32; 4]]) -> Result<(), String> {
    if points.is_empty() || points.len() > MAX_TRANSFER_POINTS {
        return Err(format!("transfer: 1 to {MAX_TRANSFER_POINTS} colour points, not {}", points.len()));
    }
    for &[v, r, g, b] in points {
        if !(v.is_finite() && v.abs() <= MAX_COORDINATE) {
            return Err(format!("transfer: value {v} must be finite and within {MAX_COORDINATE}"));
        }
        if ![r, g, b].iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(format!("transfer: colour [{r}, {g}, {b}] at value {v} must be within 0 to 1"));
        }
    }
    Ok(())
}

fn validate_settings(s: &SettingsChange) -> Result<(), String> {
    if let Some(n) = s.spp
        && !(1..=MAX_SPP).contains(&n)
    {
        return Err(format!("spp {n}: must be between 1 and {MAX_SPP}"));
    }
    if let Some(n) = s.max_depth
        && !(1..=MAX_DEPTH).contains(&n)
    {
        return Err(format!("max_depth {n}: must be between 1 and {MAX_DEPTH}"));
    }
    if let Some(e) = s.exposure
        && !(e.is_finite() && e.abs() <= MAX_EXPOSURE)
    {
        return Err(format!(
            "exposure {e}: must be finite, between -{MAX_EXPOSURE} and {MAX_EXPOSURE} stops"
        ));
    }
    if let Some(q) = s.quality
        && !(1..=100).contains(&q)
    {
        return Err(format!("quality {q}: must be between 1 and 100"));
    }
    for (name, v) in [("width", s.width), ("height", s.height)] {
        if let Some(v) = v
            && !(MIN_SIZE..=MAX_SIZE).contains(&v)
        {
            return Err(format!("{name} {v}: must be between {MIN_SIZE} and {MAX_SIZE}"));
        }
    }
    if let Some(r) = s.refine
        && r > MAX_REFINE
    {
        return Err(format!("refine {r}: at most {MAX_REFINE} rounds"));
    }
    for (name, v) in [("patch_size", s.patch_size), ("element_size", s.element_size)] {
        if let Some(v) = v
            && !(v.is_finite() && (0.0..=MAX_COORDINATE).contains(&v))
        {
            return Err(format!(
                "{name} {v}: must be 0 (the default) or a positive size within {MAX_COORDINATE}"
            ));
        }
    }
    if let Some(v) = s.iso
        && !(v.is_finite() && v.abs() <= MAX_COORDINATE)
    {
        return Err(format!("iso {v}: the level must be finite and within {MAX_COORDINATE}"));
    }
    if let Some(c) = s.clip {
        for a in 0..3 {
            let (lo, hi) = (c[2 * a], c[2 * a + 1]);
            if !(0.0..=1.0).contains(&lo) || !(0.0..=1.0).contains(&hi) || lo >= hi {
                return Err(format!(
                    "clip {:?}: each axis needs 0 <= start < end <= 1, not {lo} to {hi}",
                    ["x", "y", "z"][a]
                ));
            }
        }
    }
    if let Some(d) = s.cells
        && d > MAX_CELL_DEPTH
    {
        return Err(format!("cells {d}: the depth is at most {MAX_CELL_DEPTH}"));
    }
    if let Some(k) = s.step
        && k > MAX_STEP
    {
        return Err(format!("step {k}: at most {MAX_STEP}"));
    }
    Ok(())
}

/// serde's messages may carry line breaks; replies are one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_messages_parse() {
        let m = ClientMessage::parse(r#"{"type":"camera","eye":[0,1,5],"target":[0,1,0],"up":[0,1,0]}"#);
        assert!(matches!(m, Ok(ClientMessage::Camera { interactive: false, .. })), "{m:?}");
        let m = ClientMessage::parse(r#"{"type":"settings","method":"raster","cull":{"hzb":true},"spp":4}"#);
        let Ok(ClientMessage::Settings(s)) = m else { panic!("{m:?}") };
        assert_eq!(s.method, Some(Method::Raster));
        assert_eq!(s.cull, Some(CullStages { hzb: true, ..Default::default() }));
        assert_eq!(
            ClientMessage::parse(r#"{"type":"save"}"#),
            Ok(ClientMessage::Save { what: SaveKind::Png })
        );
        assert_eq!(
            ClientMessage::parse(r#"{"type":"save","what":"transfer"}"#),
            Ok(ClientMessage::Save { what: SaveKind::Transfer })
        );
    }

    #[test]
    fn hostile_messages_are_refused_with_a_reason() {
        let long = format!(r#"{{"type":"save","x":"{}"}}"#, "a".repeat(MAX_MESSAGE_BYTES));
        for (text, says) in [
            ("not json", "bad message"),
            (r#"{"type":"explode"}"#, "unknown variant"),
            (r#"{"type":"settings","method":"teleport"}"#, "unknown variant"),
            (r#"{"type":"settings","spp":"many"}"#, "invalid type"),
            (r#"{"type":"settings","spp":0}"#, "spp 0"),
            (r#"{"type":"settings","spp":99999999999}"#, "invalid value"),
            (r#"{"type":"settings","width":100000}"#, "width 100000"),
            (r#"{"type":"settings","exposure":1e30}"#, "exposure"),
            (r#"{"type":"settings","quality":0}"#, "quality 0"),
            (r#"{"type":"settings","refine":4}"#, "refine 4"),
            (r#"{"type":"settings","step":65}"#, "step 65"),
            (r#"{"type":"settings","patch_size":-1}"#, "patch_size -1"),
            (r#"{"type":"settings","element_size":1e30}"#, "element_size"),
            (r#"{"type":"settings","wireframe":"yes"}"#, "invalid type"),
            (r#"{"type":"settings","god":1}"#, "invalid type"),
            (r#"{"type":"settings","cells":33}"#, "cells 33"),
            (r#"{"type":"settings","iso":1e30}"#, "iso"),
            (r#"{"type":"settings","clip":[0,1,0.6,0.4,0,1]}"#, "clip \"y\""),
            (r#"{"type":"settings","clip":[0,1,0,1,0,2]}"#, "clip \"z\""),
            (r#"{"type":"settings","clip":[0,1,0,1]}"#, "invalid length"),
            (r#"{"type":"settings","iso":"half"}"#, "invalid type"),
            (r#"{"type":"settings","path":"/etc/passwd"}"#, "unknown field"),
            (r#"{"type":"camera","eye":[0,0,0],"target":[0,0,0],"up":[0,1,0]}"#, "same point"),
            (r#"{"type":"camera","eye":[0,0,1],"target":[0,0,0],"up":[0,0,1]}"#, "along the view"),
            (r#"{"type":"camera","eye":[1e9,0,1],"target":[0,0,0],"up":[0,1,0]}"#, "finite"),
            (r#"{"type":"camera","eye":[0,0],"target":[0,0,0],"up":[0,1,0]}"#, "invalid length"),
            (r#"{"type":"transfer","opacity":[]}"#, "1 to 256"),
            (r#"{"type":"transfer","opacity":[[0,2]]}"#, "opacity 2"),
            (r#"{"type":"transfer","opacity":[[1e30,0.5]]}"#, "finite"),
            (r#"{"type":"transfer"}"#, "give opacity"),
            (r#"{"type":"transfer","colors":[[0,1,2,0]]}"#, "within 0 to 1"),
            (r#"{"type":"transfer","colors":[[0,1,1]]}"#, "invalid length"),
            (r#"{"type":"save","what":"passwords"}"#, "unknown variant"),
            (r#"{"type":"save","what":"png","path":"/tmp/x"}"#, "unknown field"),
            (&long, "refused"),
        ] {
            match ClientMessage::parse(text) {
                Ok(m) => panic!("{text:.60} was accepted as {m:?}"),
                Err(e) => {
                    assert!(e.contains(says), "{text:.60}: {e}");
                    assert!(!e.contains('\n'), "{e}");
                }
            }
        }
    }
}
