//! Mitsuba 3's participating media: `<medium type="homogeneous">` and `"heterogeneous"` (a
//! `gridvolume` of densities, see [`super::grid_volume`]), at the top level with an `id` or
//! nested in a shape, and the `interior` / `exterior` media of shapes.
//!
//! Mitsuba attaches media to the surfaces that bound them, as pbrt's `MediumInterface` does;
//! Prism keeps a medium inside the closed surfaces of one material
//! ([`crate::Medium::inside`]). A shape that light crosses (a `null` or `dielectric` BSDF)
//! and whose two sides hold different media becomes a copy of its material that bounds its
//! interior medium (vacuum for a glass ball in fog, whose exterior is the fog). An opaque
//! shape keeps its material: light never crosses it, and the medium beside it is the one
//! its enclosing surface bounds. So a medium that is only ever a shape's exterior, never the
//! interior of a surface light crosses, has nothing in Prism that bounds it, and is refused
//! (as are media around the camera, which would need the same).

use super::{Doc, Loader, Prop, Val};
use crate::error::{Result, SceneError};
use crate::{DensityGrid, GridEdge};
use glam::{Affine3A, DMat4, DVec3};
use prism_core::Rgb;
use roxmltree::Node;
use std::sync::Arc;

/// A medium's coefficients per unit length (per unit density in a grid), its
/// Henyey-Greenstein `g`, and a heterogeneous medium's densities.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct MediumDef {
    pub sigma_a: Rgb,
    pub sigma_s: Rgb,
    pub g: f32,
    pub density: Option<Arc<DensityGrid>>,
}

/// What the reader keeps of the media while it reads shapes.
#[derive(Default)]
pub(super) struct MediaState {
    /// Media with an `id`, and anonymous ones nested in shapes (under generated names).
    pub defs: std::collections::HashMap<String, MediumDef>,
    /// Copies of materials that bound a medium inside them, by (material, medium name).
    pub bounding: std::collections::HashMap<(u32, String), u32>,
    /// Media bounded by some shape that light crosses.
    pub bounded: std::collections::HashSet<String>,
    /// Media named as a shape's exterior, with the error to report if nothing bounds them.
    pub exteriors: Vec<(String, SceneError)>,
    pub anonymous: usize,
}

/// Which side of a shape a medium is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Side {
    Interior,
    Exterior,
}

impl Loader {
    /// A `<medium>` element: `homogeneous` with `sigma_t` and `albedo` (floats or rgb),
    /// `scale`, and a nested `<phase>` (`isotropic`, or `hg` with `g`); `heterogeneous`, the
    /// same with `sigma_t` a `<volume type="gridvolume">` (one channel).
    pub(super) fn medium(&mut self, d: &Doc, n: Node) -> Result<MediumDef> {
        let p = self.plugin(d, n)?;
        let heterogeneous = match p.ty.as_str() {
            "homogeneous" => false,
            "heterogeneous" => true,
            other => {
                return Err(
                    d.err(n, format!("medium \"{other}\" is not supported (homogeneous, heterogeneous)"))
                );
            }
        };
        let (mut g, mut grid) = (0.0, None);
        for &c in &p.children {
            match (c.tag_name().name(), c.attribute("name")) {
                ("phase", _) => g = self.phase(d, c)?,
                ("volume", Some("sigma_t")) if heterogeneous && grid.is_none() => grid = Some(c),
                ("volume", name) if heterogeneous => {
                    return Err(d.err(
                        c,
                        format!("volume \"{}\": only a sigma_t grid is supported", name.unwrap_or("")),
                    ));
                }
                _ => return Err(d.err(c, format!("not supported inside {}", d.describe(n)))),
            }
        }
        let density = match grid {
            Some(c) => Some(Arc::new(self.sigma_t_grid(d, c)?)),
            None if heterogeneous => {
                return Err(
                    d.err(n, "a heterogeneous medium needs a <volume name=\"sigma_t\" type=\"gridvolume\">")
                );
            }
            None => None,
        };
        let coefficient = |name: &str, default: f64| -> Result<Rgb> {
            match p.get(name) {
                None => Ok(Rgb::splat(default as f32)),
                Some(Prop { val: Val::Float(v), .. }) | Some(Prop { val: Val::Flat(v), .. }) => {
                    Ok(Rgb::splat(*v as f32))
                }
                Some(Prop { val: Val::Int(v), .. }) => Ok(Rgb::splat(*v as f32)),
                Some(Prop { val: Val::Rgb(c), .. }) => Ok(*c),
                Some(q) => {
                    Err(d.err(q.node, format!("{name}: expected a float or rgb, not {}", q.val.kind())))
                }
            }
        };
        let sigma_t = coefficient("sigma_t", 1.0)?;
        let albedo = coefficient("albedo", 0.75)?;
        let scale = p.float(d, "scale", 1.0)? as f32;
        // Whether Mitsuba samples emitters from inside the medium changes its noise, not its
        // image.
        p.ignore(&["sample_emitters"]);
        self.check_unused(d, &p)?;
        if !(sigma_t.is_finite() && sigma_t.min_element() >= 0.0 && scale.is_finite() && scale >= 0.0) {
            return Err(d.err(n, "sigma_t and scale must be finite and >= 0"));
        }
        if !(albedo.is_finite() && albedo.min_element() >= 0.0 && albedo.max_element() <= 1.0) {
            return Err(d.err(n, "albedo must be in [0, 1]"));
        }
        let sigma_t = sigma_t * scale;
        Ok(MediumDef { sigma_a: sigma_t * (Rgb::ONE - albedo), sigma_s: sigma_t * albedo, g, density })
    }

    /// A heterogeneous medium's `<volume name="sigma_t" type="gridvolume">`: its `.vol` file
    /// (`filename`), placed by `to_world` on the unit cube, or on the file's own box with
    /// `use_grid_bbox`. Trilinear filtering and the `clamp` wrap mode only (other volumes,
    /// `albedo` grids among them, are refused by [`Loader::medium`]).
    fn sigma_t_grid(&self, d: &Doc, c: Node) -> Result<DensityGrid> {
        let v = self.plugin(d, c)?;
        self.no_children(d, &v)?;
        if v.ty != "gridvolume" {
            return Err(d.err(c, format!("volume \"{}\" is not supported (gridvolume)", v.ty)));
        }
        let file = v.filename(d)?;
        v.only(d, "filter_type", "trilinear")?;
        v.only(d, "wrap_mode", "clamp")?;
        let to_world = v.transform(d, "to_world")?;
        let use_bbox = v.bool(d, "use_grid_bbox", false)?;
        // `raw` only changes how 3-channel (colour) grids are read.
        v.ignore(&["raw"]);
        self.check_unused(d, &v)?;
        let vol = super::grid_volume::read_vol(&self.find(&file)).map_err(|e| d.err(c, e))?;
        if vol.channels != 1 {
            return Err(d.err(
                c,
                format!("{file}: a sigma_t grid of {} channels is not supported (1)", vol.channels),
            ));
        }
        let mut grid_to_world = to_world;
        if use_bbox {
            let (lo, hi) =
                (DVec3::from(vol.bbox_min.map(f64::from)), DVec3::from(vol.bbox_max.map(f64::from)));
            if (hi - lo).min_element().is_nan() || (hi - lo).min_element() <= 0.0 {
                return Err(d.err(c, format!("{file}: use_grid_bbox with an empty box")));
            }
            grid_to_world = to_world * DMat4::from_translation(lo) * DMat4::from_scale(hi - lo);
        }
        let det = grid_to_world.determinant();
        if !(det.is_finite() && det.abs() > 1e-30) {
            return Err(d.err(c, "gridvolume: to_world is singular"));
        }
        let to_grid = Affine3A::from_mat4(grid_to_world.inverse().as_mat4());
        DensityGrid::new(vol.dims, vol.values, to_grid, GridEdge::Clamp)
            .map_err(|e| d.err(c, format!("{file}: {e}")))
    }

    /// The Henyey-Greenstein `g` of a medium's `<phase>` element `c`.
    fn phase(&self, d: &Doc, c: Node) -> Result<f32> {
        let ph = self.plugin(d, c)?;
        self.no_children(d, &ph)?;
        let g = match ph.ty.as_str() {
            "isotropic" => 0.0,
            "hg" => ph.float(d, "g", 0.8)?,
            other => {
                return Err(d.err(c, format!("phase function \"{other}\" is not supported (isotropic, hg)")));
            }
        };
        self.check_unused(d, &ph)?;
        if !(-1.0 < g && g < 1.0) {
            return Err(d.err(c, format!("hg: g {g} is not in (-1, 1)")));
        }
        Ok(g as f32)
    }

    /// A shape's `<ref name="interior|exterior" id>` or nested `<medium name="...">`: which
    /// side, and the medium's name. `None` when `c` is not a medium at all.
    pub(super) fn shape_medium(&mut self, d: &Doc, c: Node) -> Result<Option<(Side, String)>> {
        let tag = c.tag_name().name();
        let side = match c.attribute("name") {
            Some("interior") => Side::Interior,
            Some("exterior") => Side::Exterior,
            _ if tag == "medium" => {
                return Err(d.err(c, "a shape's <medium> needs name=\"interior\" or name=\"exterior\""));
            }
            _ => return Ok(None),
        };
        let name = match tag {
            "ref" => {
                self.only_attrs(d, c, &["id", "name"])?;
                let id = self.req_attr(d, c, "id")?;
                if !self.media.defs.contains_key(&id) {
                    return Err(d.err(c, format!("no <medium> with id \"{id}\"")));
                }
                id
            }
            "medium" => {
                let def = self.medium(d, c)?;
                self.media.anonymous += 1;
                let name = match self.attr(d, c, "id")? {
                    Some(id) => id,
                    None => format!("medium#{}", self.media.anonymous),
                };
                self.media.defs.insert(name.clone(), def);
                name
            }
            _ => return Ok(None),
        };
        Ok(Some((side, name)))
    }

    /// The material a shape of `material` uses with media `interior` and `exterior` on its
    /// sides (see the module docs); `err` is what to report if the exterior turns out to be
    /// bounded by nothing (given when there is an exterior).
    pub(super) fn with_media(
        &mut self,
        material: u32,
        interior: Option<String>,
        exterior: Option<String>,
        err: Option<SceneError>,
    ) -> u32 {
        if interior == exterior {
            return material;
        }
        if let (Some(e), Some(err)) = (&exterior, err) {
            self.media.exteriors.push((e.clone(), err));
        }
        if self.scene.materials[material as usize].transparency <= 0.0 {
            return material;
        }
        let inside = interior.unwrap_or_default();
        let key = (material, inside.clone());
        if let Some(&i) = self.media.bounding.get(&key) {
            return i;
        }
        let def = match self.media.defs.get(&inside) {
            Some(m) => m.clone(),
            None => MediumDef { sigma_a: Rgb::ZERO, sigma_s: Rgb::ZERO, g: 0.0, density: None },
        };
        if !inside.is_empty() {
            self.media.bounded.insert(inside);
        }
        let i = self.scene.add_bounding_material(material, def.sigma_a, def.sigma_s, def.g, def.density);
        self.media.bounding.insert(key, i);
        i
    }

    /// Refuse a medium that is some shape's exterior but that no surface light crosses
    /// bounds (see the module docs).
    pub(super) fn check_media_bounded(&mut self) -> Result<()> {
        let exteriors = std::mem::take(&mut self.media.exteriors);
        for (name, err) in exteriors {
            if !self.media.bounded.contains(&name) {
                return Err(err);
            }
        }
        Ok(())
    }
}
