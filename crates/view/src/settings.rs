//! What every client sees: one set of settings and one camera, shared, so that all clients
//! watch the same frames (rendered once).

use crate::protocol::{
    CameraPose, CellStructure, CullStages, Format, Method, SettingsChange, ShadingMode, ToneCurve,
};
use prism_core::tonemap::{ToneMap, ToneSettings};
use prism_raster::Shading;
use prism_raster::cull::{Backface, CullOptions, DEFAULT_DETAIL};
use serde::Serialize;

/// The viewer's settings (validated: see [`crate::protocol`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Settings {
    pub method: Method,
    /// Samples per pixel a progressive method accumulates before it stops.
    pub spp: u32,
    pub max_depth: u32,
    pub exposure: f32,
    pub tonemap: ToneCurve,
    pub cull: CullStages,
    pub shading: ShadingMode,
    pub format: Format,
    /// JPEG quality, 1 to 100.
    pub quality: u8,
    pub width: u32,
    pub height: u32,
    /// Raster: the god camera's view (see [`crate::god`]) instead of the main camera's.
    pub god: bool,
    /// Raster: the object hierarchy's cells at this depth over the frame (0: none).
    pub cells: u32,
    /// `cost`: the structure whose cells are drawn.
    pub structure: CellStructure,
    /// Volumes: the `iso` method's level.
    pub iso: f32,
    /// Volumes: the box kept (see [`crate::clip`]).
    pub clip: [f32; 6],
    /// Radiosity: the patches and elements over the image.
    pub wireframe: bool,
    /// Radiosity: rounds of adaptive subdivision the solve makes.
    pub refine: u32,
    /// Radiosity: 0 the solution, k the k-th snapshot along the solve.
    pub step: u32,
    /// Radiosity: the patch and element sizes solved with (0: the scene's defaults).
    pub patch_size: f32,
    pub element_size: f32,
}

impl Default for Settings {
    /// A scene's defaults (as [`crate::initial_settings`] gives a scene that asks nothing).
    fn default() -> Self {
        Settings {
            method: Method::Path,
            spp: 64,
            max_depth: 8,
            exposure: 0.0,
            tonemap: ToneCurve::Clamp,
            cull: CullStages::conservative(),
            shading: ShadingMode::Phong,
            format: Format::Jpeg,
            quality: 85,
            width: 640,
            height: 480,
            god: false,
            cells: 0,
            structure: CellStructure::Bvh,
            iso: 0.0,
            clip: crate::clip::NONE,
            wireframe: false,
            refine: 0,
            step: 0,
            patch_size: 0.0,
            element_size: 0.0,
        }
    }
}

/// Which part of the work a change invalidates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Invalidates {
    Nothing,
    /// Exposure, tone curve, format: the same radiance, encoded again.
    Encoding,
    /// Anything that changes the radiance: render again from the first pass.
    Render,
}

impl Settings {
    /// Apply a change (already validated) and say what it invalidates.
    pub fn apply(&mut self, c: &SettingsChange) -> Invalidates {
        let before = self.clone();
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = c.$f { self.$f = v; } )* };
        }
        set!(
            method,
            spp,
            max_depth,
            exposure,
            tonemap,
            cull,
            shading,
            format,
            quality,
            width,
            height,
            god,
            cells,
            structure,
            iso,
            clip,
            wireframe,
            refine,
            step,
            patch_size,
            element_size
        );
        let render_same = Settings {
            exposure: before.exposure,
            tonemap: before.tonemap,
            format: before.format,
            quality: before.quality,
            spp: before.spp,
            ..self.clone()
        } == before;
        if !render_same {
            Invalidates::Render
        } else if *self != before {
            // More or fewer samples continue or stop the accumulation: encode what is there.
            Invalidates::Encoding
        } else {
            Invalidates::Nothing
        }
    }

    pub fn tone(&self) -> ToneSettings {
        let tonemap = match self.tonemap {
            ToneCurve::Clamp => ToneMap::Clamp,
            ToneCurve::Reinhard => ToneMap::Reinhard,
            ToneCurve::Filmic => ToneMap::Filmic,
        };
        ToneSettings { exposure: self.exposure, tonemap }
    }

    pub fn raster_shading(&self) -> Shading {
        match self.shading {
            ShadingMode::Flat => Shading::Flat,
            ShadingMode::Gouraud => Shading::Gouraud,
            ShadingMode::Phong => Shading::Phong,
        }
    }

    pub fn cull_options(&self) -> CullOptions {
        let s = self.cull;
        CullOptions {
            detail: s.detail.then_some(DEFAULT_DETAIL),
            backface: s.backface.then_some(Backface::ObjectSpace),
            frustum: s.frustum,
            hzb: s.hzb,
            pvs: s.pvs,
            portals: s.portals,
        }
    }
}

/// The shared state the sockets change and the render thread reads.
#[derive(Clone, Debug)]
pub struct ViewState {
    pub settings: Settings,
    pub pose: CameraPose,
    /// The user is dragging or flying until then: progressive methods preview. A deadline,
    /// not a flag, so a client that vanishes mid-drag does not leave previews forever.
    pub interactive_until: Option<std::time::Instant>,
    /// Volumes: the page's opacity points (`None`: the transfer function the volume came with).
    pub opacity: Option<Vec<(f32, f32)>>,
    /// Volumes: the page's colour points (`None`: the volume's own).
    pub colors: Option<Vec<(f32, [f32; 3])>>,
    /// Bumped by every change that needs a new render; the render thread compares.
    pub render_generation: u64,
    /// Bumped by changes that need only a new encoding.
    pub encode_generation: u64,
}

impl ViewState {
    pub fn interactive(&self, now: std::time::Instant) -> bool {
        self.interactive_until.is_some_and(|t| now < t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> Settings {
        Settings { width: 64, height: 64, ..Default::default() }
    }

    #[test]
    fn changes_invalidate_what_they_touch() {
        let mut s = settings();
        assert_eq!(s.apply(&SettingsChange::default()), Invalidates::Nothing);
        assert_eq!(
            s.apply(&SettingsChange { exposure: Some(1.0), ..Default::default() }),
            Invalidates::Encoding
        );
        assert_eq!(s.exposure, 1.0);
        assert_eq!(s.apply(&SettingsChange { spp: Some(128), ..Default::default() }), Invalidates::Encoding);
        assert_eq!(
            s.apply(&SettingsChange { method: Some(Method::Raster), ..Default::default() }),
            Invalidates::Render
        );
        assert_eq!(s.apply(&SettingsChange { width: Some(32), ..Default::default() }), Invalidates::Render);
        assert_eq!(s.apply(&SettingsChange { width: Some(32), ..Default::default() }), Invalidates::Nothing);
        // Every field of a change is applied.
        let all = SettingsChange {
            god: Some(true),
            cells: Some(4),
            wireframe: Some(true),
            refine: Some(2),
            step: Some(3),
            patch_size: Some(0.5),
            element_size: Some(0.125),
            ..Default::default()
        };
        assert_eq!(s.apply(&all), Invalidates::Render);
        assert!(s.god && s.cells == 4 && s.wireframe && s.refine == 2 && s.step == 3, "{s:?}");
        assert!(s.patch_size == 0.5 && s.element_size == 0.125, "{s:?}");
    }

    #[test]
    fn cull_stages_map_to_the_culler() {
        let mut s = settings();
        assert_eq!(s.cull_options(), CullOptions::conservative());
        s.cull = CullStages::default();
        assert!(s.cull_options().is_none());
    }
}
