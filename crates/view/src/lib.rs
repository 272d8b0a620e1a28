//! `prism view`: every Prism renderer interactive in the browser.
//!
//! A local web server ([`server`], axum on tokio) serves one embedded page and a WebSocket.
//! The page sends camera moves and settings as JSON ([`protocol`]); one render thread
//! ([`engine`]) renders on every core with the existing renderers ([`tracer`]: raycast,
//! Whitted, path, bdpt and SPPM as progressive passes; [`rasterize`]: the z-buffer with its
//! culling stages, and the BSP painter; [`radiosity`]: a solution walked through with the
//! rasterizer; [`volume`] and [`iso`]: the volume renderers) and publishes each frame once,
//! compressed ([`encode`]) with its statistics ([`frame`]), to every client. The browser
//! only displays. Views that show the technique: the [`god`] camera, hierarchy [`cells`],
//! traversal [`cost`]; [`lines`] draws over frames; [`save`] writes EXR, cameras and
//! transfer functions.
//!
//! Start one with [`start`]; the `prism` CLI loads the scene and hands it over.

pub mod access;
pub mod bench;
pub mod bsp_cells;
pub mod camera;
pub mod cells;
pub mod clip;
pub mod cost;
pub mod encode;
pub mod engine;
pub mod frame;
pub mod god;
pub mod iso;
pub mod lines;
pub mod protocol;
pub mod radiosity;
pub mod rasterize;
pub mod save;
pub mod server;
pub mod settings;
pub mod solver;
pub mod srgb;
pub mod tracer;
pub mod volume;

use engine::{Engine, Shared};
use prism_raster::RasterScene;
use prism_raster::cull::Culler;
use prism_raster::worlds::World;
use protocol::{CullStages, Format, Method, ShadingMode, ToneCurve};
use serde_json::json;
use settings::{Settings, ViewState};
use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Condvar, Mutex};
use tokio::sync::watch;
use volume::VolumeTarget;

#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("cannot listen on {addr}: {source}")]
    Bind { addr: SocketAddr, source: std::io::Error },
    #[error("{0}")]
    Setup(String),
}

/// How to serve and what to show first (the page changes everything but the address).
#[derive(Clone, Debug)]
pub struct Options {
    pub host: IpAddr,
    /// 0: any free port.
    pub port: u16,
    /// Default: `raster` for the rasterizer's worlds (with cells or a camera path), `path`
    /// for everything else.
    pub method: Option<Method>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: Option<u32>,
    pub max_depth: Option<u32>,
    /// Require this token (default: a random one unless `host` is loopback).
    pub token: Option<String>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            host: IpAddr::from([127, 0, 0, 1]),
            port: 0,
            method: None,
            width: None,
            height: None,
            spp: None,
            max_depth: None,
            token: None,
        }
    }
}

/// A running viewer: the server and its render thread, stopped when dropped.
pub struct Viewer {
    /// The page's address, with the token when there is one.
    pub url: String,
    pub addr: SocketAddr,
    pub token: Option<String>,
    shared: Arc<Shared>,
    runtime: Option<tokio::runtime::Runtime>,
    server: Option<tokio::task::JoinHandle<std::io::Result<()>>>,
    engine: Option<std::thread::JoinHandle<()>>,
}

/// The settings a viewer starts with.
pub fn initial_settings(world: &World, o: &Options) -> Settings {
    let is_world = !world.cells.is_empty() || world.path.len() > 1;
    let cam = &world.scene.camera;
    let clamp = |v: u32| v.clamp(protocol::MIN_SIZE, protocol::MAX_SIZE);
    Settings {
        method: o.method.unwrap_or(if is_world { Method::Raster } else { Method::Path }),
        spp: o.spp.unwrap_or(world.scene.settings.spp.max(64)).clamp(1, protocol::MAX_SPP),
        max_depth: o.max_depth.unwrap_or(world.scene.settings.max_depth).clamp(1, protocol::MAX_DEPTH),
        exposure: 0.0,
        tonemap: ToneCurve::Clamp,
        cull: CullStages::conservative(),
        shading: ShadingMode::Phong,
        format: Format::Jpeg,
        quality: 85,
        width: clamp(o.width.unwrap_or(cam.width)),
        height: clamp(o.height.unwrap_or(cam.height)),
        god: false,
        cells: 0,
        structure: protocol::CellStructure::Bvh,
        iso: 0.0,
        clip: clip::NONE,
        wireframe: false,
        refine: 0,
        step: 0,
        patch_size: 0.0,
        element_size: 0.0,
    }
}

/// What a viewer shows.
pub enum Target {
    /// A scene, mesh or built-in (any scene becomes a world with one camera and no cells).
    World(Box<World>),
    Volume(Box<VolumeTarget>),
}

impl From<World> for Target {
    fn from(w: World) -> Target {
        Target::World(Box::new(w))
    }
}

/// A target made ready: its first settings and camera, the hello message, the renderers'
/// inputs.
struct Prepared {
    settings: Settings,
    pose: protocol::CameraPose,
    hello: serde_json::Value,
    methods: Vec<Method>,
    world: Option<World>,
    culler: Option<Culler>,
    volume: Option<VolumeTarget>,
}

fn limits() -> serde_json::Value {
    json!({
        "min_size": protocol::MIN_SIZE, "max_size": protocol::MAX_SIZE,
        "max_spp": protocol::MAX_SPP, "max_depth": protocol::MAX_DEPTH,
        "max_transfer_points": protocol::MAX_TRANSFER_POINTS,
    })
}

fn prepare_world(world: World, o: &Options) -> Result<Prepared, ViewError> {
    let mut settings = initial_settings(&world, o);
    if !Method::SURFACE.contains(&settings.method) {
        settings.method = Method::Path;
    }
    // The rasterizer's structures first when it draws the first frame (they also give the
    // bounds the orbit turns about); else only a tessellation for the bounds.
    let bounds =
        if settings.method == Method::Raster { None } else { Some(RasterScene::new(&world.scene).bounds) };
    let (world, culler, bounds) = match bounds {
        Some(b) => (Some(world), None, b),
        None => {
            let c = Culler::new(world);
            let b = c.scene().bounds;
            (None, Some(c), b)
        }
    };
    let Some(w) = world.as_ref().or(culler.as_ref().map(|c| c.world())) else {
        return Err(ViewError::Setup("no world to show".into()));
    };
    let pose = camera::pose_of(&w.scene.camera, &bounds);
    // The world's camera path (city, rooms), for the page to play back.
    let path: Vec<_> = if w.path.len() > 1 {
        w.path.iter().map(|c| camera::pose_of(c, &bounds)).collect()
    } else {
        Vec::new()
    };
    let hello = json!({
        "type": "hello",
        "scene": w.scene.name,
        "methods": Method::SURFACE.iter().map(|m| m.name()).collect::<Vec<_>>(),
        "triangles": w.scene.triangle_count(),
        "objects": w.scene.objects.len(),
        "default_camera": pose,
        "path": path,
        "bounds": [bounds.min.to_array(), bounds.max.to_array()],
        "preview_divisor": tracer::PREVIEW_DIVISOR,
        "limits": limits(),
    });
    Ok(Prepared { settings, pose, hello, methods: Method::SURFACE.to_vec(), world, culler, volume: None })
}

fn prepare_volume(v: VolumeTarget, o: &Options) -> Prepared {
    let clamp = |v: u32| v.clamp(protocol::MIN_SIZE, protocol::MAX_SIZE);
    let (width, height) = (clamp(o.width.unwrap_or(512)), clamp(o.height.unwrap_or(512)));
    let settings = Settings {
        method: o.method.filter(|m| Method::VOLUME.contains(m)).unwrap_or(Method::Dvr),
        spp: 1,
        max_depth: 1,
        exposure: 0.0,
        tonemap: ToneCurve::Clamp,
        cull: CullStages::default(),
        shading: ShadingMode::Phong,
        format: Format::Jpeg,
        quality: 85,
        width,
        height,
        god: false,
        cells: 0,
        structure: protocol::CellStructure::Bvh,
        iso: 0.5 * (v.volume.value_range().0 + v.volume.value_range().1),
        clip: clip::NONE,
        wireframe: false,
        refine: 0,
        step: 0,
        patch_size: 0.0,
        element_size: 0.0,
    };
    let bounds = v.bounds();
    let pose = camera::pose_of(&v.camera(width, height), &bounds);
    let hello = json!({
        "type": "hello",
        "scene": v.name,
        "methods": Method::VOLUME.iter().map(|m| m.name()).collect::<Vec<_>>(),
        "triangles": 0,
        "objects": 0,
        "default_camera": pose,
        "path": [],
        "bounds": [bounds.min.to_array(), bounds.max.to_array()],
        "volume": v.describe(),
        "limits": limits(),
    });
    Prepared {
        settings,
        pose,
        hello,
        methods: Method::VOLUME.to_vec(),
        world: None,
        culler: None,
        volume: Some(v),
    }
}

/// Start serving `target`: bind, start the render thread, return at once.
pub fn start(target: impl Into<Target>, o: &Options) -> Result<Viewer, ViewError> {
    let token = match (&o.token, o.host.is_loopback()) {
        (Some(t), _) => Some(t.clone()),
        (None, true) => None,
        (None, false) => Some(access::random_token().map_err(ViewError::Setup)?),
    };
    let Prepared { settings, pose, hello, methods, world, culler, volume } = match target.into() {
        Target::World(w) => prepare_world(*w, o)?,
        Target::Volume(v) => prepare_volume(*v, o),
    };
    let (frames, _) = watch::channel(None);
    let shared = Arc::new(Shared {
        state: Mutex::new(ViewState {
            settings,
            pose,
            interactive_until: None,
            opacity: None,
            colors: None,
            render_generation: 0,
            encode_generation: 0,
        }),
        wake: Condvar::new(),
        cancel: AtomicBool::new(false),
        cancel_extraction: AtomicBool::new(false),
        frames,
        latest: Mutex::new(None),
        snippets: Mutex::new(engine::Snippets::default()),
        default_pose: pose,
        shutdown: AtomicBool::new(false),
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("prism-view-io")
        .enable_all()
        .build()
        .map_err(|e| ViewError::Setup(format!("cannot start the server's threads: {e}")))?;
    let want = SocketAddr::new(o.host, o.port);
    // Bound with std (not `block_on`), so a viewer can start inside another runtime (tests).
    let bind = |want| -> std::io::Result<tokio::net::TcpListener> {
        let l = std::net::TcpListener::bind(want)?;
        l.set_nonblocking(true)?;
        let _in_runtime = runtime.enter();
        tokio::net::TcpListener::from_std(l)
    };
    let listener = bind(want).map_err(|source| ViewError::Bind { addr: want, source })?;
    let addr = listener.local_addr().map_err(|source| ViewError::Bind { addr: want, source })?;
    let app = Arc::new(server::App {
        shared: shared.clone(),
        access: access::Access { token: token.clone(), port: addr.port() },
        hello,
        methods,
    });
    let server = runtime.spawn(async move { axum::serve(listener, server::router(app)).await });
    let engine = Engine::new(shared.clone(), world, culler, volume)
        .ok_or(ViewError::Setup("no world to show".into()))?;
    let engine = std::thread::Builder::new()
        .name("prism-view-render".into())
        .spawn(move || engine.run())
        .map_err(|e| ViewError::Setup(format!("cannot start the render thread: {e}")))?;
    let host = if addr.ip().is_unspecified() { "127.0.0.1".to_string() } else { addr.ip().to_string() };
    let host = if addr.is_ipv6() && !addr.ip().is_unspecified() { format!("[{host}]") } else { host };
    let url = match &token {
        Some(t) => format!("http://{host}:{}/?token={t}", addr.port()),
        None => format!("http://{host}:{}/", addr.port()),
    };
    Ok(Viewer {
        url,
        addr,
        token,
        shared,
        runtime: Some(runtime),
        server: Some(server),
        engine: Some(engine),
    })
}

impl Viewer {
    /// Serve until the server fails (or forever).
    pub fn wait(mut self) -> Result<(), ViewError> {
        let (Some(rt), Some(server)) = (self.runtime.as_ref(), self.server.take()) else { return Ok(()) };
        match rt.block_on(server) {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(ViewError::Setup(format!("the server stopped: {e}"))),
            Err(e) => Err(ViewError::Setup(format!("the server stopped: {e}"))),
        }
    }

    /// The WebSocket address (with the token when there is one).
    pub fn ws_url(&self) -> String {
        let base = self.url.replacen("http://", "ws://", 1);
        match base.split_once("/?") {
            Some((b, q)) => format!("{b}/ws?{q}"),
            None => format!("{base}ws"),
        }
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        self.shared.stop();
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_background();
        }
        if let Some(e) = self.engine.take() {
            let _ = e.join();
        }
    }
}
