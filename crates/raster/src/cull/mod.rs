//! The culling pipeline of section 12, each stage switchable and counted, run before the
//! rasterizer draws:
//!
//! 1. potentially visible sets: the camera's cell's precomputed (sampled) set ([`pvs`]);
//! 2. portals: rooms reached through portals in view, with narrowed rectangles, and mirrors
//!    as portals into the reflected world ([`portals`]);
//! 3. a walk down a hierarchy of object boxes ([`bvh`]) testing, per node and then per
//!    object: the view frustum with plane masking ([`frustum`]); the projected size against
//!    a detail threshold ([`project`]); Greene's z-pyramid over an occluder pass ([`hzb`]);
//! 4. backface culling of the survivors' triangles, in object space before the transform or
//!    in screen space after it ([`backface`]).
//!
//! Every stage but detail culling (lossy on purpose) and the PVS (sampled) only drops what
//! cannot be seen: the image is the same, pixel for pixel, as drawing everything.

pub mod backface;
pub mod bench;
pub mod bvh;
mod culler;
pub mod draw;
pub mod frustum;
pub mod hzb;
mod occluders;
pub mod portals;
pub mod project;
pub mod pvs;
pub mod stats;
mod view;

pub use bench::{BenchRow, bench, bench_configs, format_table, run_path};
pub use culler::{Culler, render_culled};
pub use stats::{CullStats, StageStats};

use std::fmt;
use std::str::FromStr;

/// Where backface culling tests a triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backface {
    /// The normal-dot-view test in world space, before the vertex transform.
    ObjectSpace,
    /// The winding of the projected triangle, after transform and clipping.
    ScreenSpace,
}

/// Which stages run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CullOptions {
    /// Drop objects whose projected box is smaller than this many pixels (its larger side).
    pub detail: Option<f32>,
    pub backface: Option<Backface>,
    pub frustum: bool,
    pub hzb: bool,
    pub pvs: bool,
    pub portals: bool,
}

/// The detail threshold `detail` alone means, in pixels.
pub const DEFAULT_DETAIL: f32 = 1.0;

impl CullOptions {
    pub const NONE: CullOptions =
        CullOptions { detail: None, backface: None, frustum: false, hzb: false, pvs: false, portals: false };

    /// The stages that never change the image: object-space backface, frustum, z-pyramid,
    /// portals.
    pub fn conservative() -> CullOptions {
        CullOptions {
            backface: Some(Backface::ObjectSpace),
            frustum: true,
            hzb: true,
            portals: true,
            ..Self::NONE
        }
    }

    /// Everything: the conservative stages, the PVS and sub-pixel detail culling.
    pub fn all() -> CullOptions {
        CullOptions { detail: Some(DEFAULT_DETAIL), pvs: true, ..Self::conservative() }
    }

    pub fn is_none(&self) -> bool {
        *self == Self::NONE
    }

    /// Parse a comma list: `none`, `all`, `conservative`, `detail` (or `detail=PIXELS`),
    /// `backface` (object space; or `backface=object|screen`), `frustum`, `hzb`, `pvs`,
    /// `portals`. Later items add to earlier ones.
    pub fn parse(s: &str) -> Result<CullOptions, String> {
        let mut o = CullOptions::NONE;
        for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let (key, value) = match item.split_once('=') {
                Some((k, v)) => (k.trim(), Some(v.trim())),
                None => (item, None),
            };
            let no_value = |o: CullOptions| match value {
                None => Ok(o),
                Some(v) => Err(format!("culling stage {key} takes no value (got {v})")),
            };
            o = match key {
                "none" => no_value(CullOptions::NONE)?,
                "all" => {
                    no_value(CullOptions { detail: o.detail.or(Some(DEFAULT_DETAIL)), ..CullOptions::all() })?
                }
                "conservative" => {
                    no_value(CullOptions { detail: o.detail, pvs: o.pvs, ..CullOptions::conservative() })?
                }
                "frustum" => no_value(CullOptions { frustum: true, ..o })?,
                "hzb" => no_value(CullOptions { hzb: true, ..o })?,
                "pvs" => no_value(CullOptions { pvs: true, ..o })?,
                "portals" => no_value(CullOptions { portals: true, ..o })?,
                "detail" => {
                    let px = match value {
                        None => DEFAULT_DETAIL,
                        Some(v) => {
                            v.parse::<f32>().ok().filter(|p| p.is_finite() && *p >= 0.0).ok_or_else(|| {
                                format!("detail threshold {v} is not a number of pixels >= 0")
                            })?
                        }
                    };
                    CullOptions { detail: Some(px), ..o }
                }
                "backface" => {
                    let b = match value {
                        None | Some("object") => Backface::ObjectSpace,
                        Some("screen") => Backface::ScreenSpace,
                        Some(v) => return Err(format!("backface culling is object or screen, not {v}")),
                    };
                    CullOptions { backface: Some(b), ..o }
                }
                _ => {
                    return Err(format!(
                        "unknown culling stage {key} (none, all, conservative, detail[=PIXELS], backface[=object|screen], frustum, hzb, pvs, portals)"
                    ));
                }
            };
        }
        Ok(o)
    }
}

impl FromStr for CullOptions {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        CullOptions::parse(s)
    }
}

/// The comma list [`CullOptions::parse`] reads back.
impl fmt::Display for CullOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut items = Vec::new();
        if let Some(px) = self.detail {
            items.push(format!("detail={px}"));
        }
        match self.backface {
            Some(Backface::ObjectSpace) => items.push("backface=object".into()),
            Some(Backface::ScreenSpace) => items.push("backface=screen".into()),
            None => {}
        }
        for (on, name) in
            [(self.frustum, "frustum"), (self.hzb, "hzb"), (self.pvs, "pvs"), (self.portals, "portals")]
        {
            if on {
                items.push(name.into());
            }
        }
        if items.is_empty() { f.write_str("none") } else { f.write_str(&items.join(",")) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_parse_and_print_back() {
        assert_eq!(CullOptions::parse("none").unwrap(), CullOptions::NONE);
        assert_eq!(CullOptions::parse("").unwrap(), CullOptions::NONE);
        let all = CullOptions::parse("all").unwrap();
        assert_eq!(all, CullOptions::all());
        assert!(all.frustum && all.hzb && all.pvs && all.portals && all.detail == Some(1.0));
        let o = CullOptions::parse("frustum, hzb,detail=2.5,backface=screen").unwrap();
        assert_eq!(
            o,
            CullOptions {
                detail: Some(2.5),
                backface: Some(Backface::ScreenSpace),
                frustum: true,
                hzb: true,
                ..CullOptions::NONE
            }
        );
        assert_eq!(CullOptions::parse(&o.to_string()).unwrap(), o);
        assert_eq!(CullOptions::parse("backface").unwrap().backface, Some(Backface::ObjectSpace));
        assert_eq!(
            CullOptions::parse("all,none,pvs").unwrap(),
            CullOptions { pvs: true, ..CullOptions::NONE }
        );
        for bad in ["frustrum", "detail=-1", "detail=x", "backface=world", "hzb=1"] {
            assert!(CullOptions::parse(bad).is_err(), "{bad}");
        }
    }
}
