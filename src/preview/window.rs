//! `aobake view`: an interactive window (winit) over the same preview pass as
//! the offscreen renders, so what an artist sees is what CI checks.
//!
//! Mouse: left drag orbits, right or middle drag pans, the wheel zooms.
//! Keys: 1 AO, 2 lit, 3 lit without AO, 4 UV charts, 5 UV coordinates, 6 bent normals,
//! L toggles the runtime compositor (`aobake-runtime`: the baked maps plus
//! live, stencil-culled inter-object AOV, lit), R resets the camera, Esc or Q
//! quits. Without a display it fails with a message, never a panic.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Mat4, Vec3};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use aobake_shaders::gpu::attachment_2d;

use super::render::DEPTH;
use super::{GpuScene, PreviewPass, PreviewScene, PreviewView};

/// Why the viewer could not run. Messages end with the file or the cause.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// No display server to open a window on.
    #[error("no display to open a window on ({0}); `aobake preview` renders offscreen to a PNG")]
    NoDisplay(String),
    /// The window or its GPU surface could not be made.
    #[error("cannot open the viewer window ({0})")]
    Window(String),
    /// Loading the model failed.
    #[error(transparent)]
    Preview(#[from] super::PreviewError),
}

/// Viewer options.
#[derive(Clone, Debug)]
pub struct ViewOptions {
    /// Initial window size, pixels. Default 1280 × 800.
    pub size: (u32, u32),
    /// What to show first. Default AO.
    pub view: PreviewView,
    /// Close after this many frames (tests, smoke checks); None = until closed. Default None.
    pub frames: Option<u32>,
    /// Falloff distance δ of the live inter-object AOV, world units; None =
    /// the bake's default ([`crate::MaxDistance::DEFAULT`]). Default None.
    pub max_distance: Option<f32>,
    /// Start with the runtime compositor on (key L). Default false.
    pub live: bool,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            size: (1280, 800),
            view: PreviewView::Ao,
            frames: None,
            max_distance: None,
            live: false,
        }
    }
}

/// Orbit camera around the model's bounds.
#[derive(Clone, Copy, Debug)]
struct Orbit {
    target: Vec3,
    radius: f32,
    yaw: f32,
    pitch: f32,
    distance: f32,
}

impl Orbit {
    fn fit(bounds: (Vec3, Vec3)) -> Self {
        let radius = ((bounds.1 - bounds.0).length() * 0.5).max(1e-6);
        Orbit {
            target: (bounds.0 + bounds.1) * 0.5,
            radius,
            yaw: std::f32::consts::FRAC_PI_4,
            pitch: 25f32.to_radians(),
            distance: radius / 20f32.to_radians().sin() * 1.05,
        }
    }

    fn eye_dir(&self) -> Vec3 {
        Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        )
    }

    fn view_proj(&self, aspect: f32) -> Mat4 {
        let eye = self.target + self.eye_dir() * self.distance;
        let near = (self.distance - self.radius * 1.5).max(self.distance * 0.001);
        let proj = Mat4::perspective_rh(
            40f32.to_radians(),
            aspect,
            near,
            self.distance + self.radius * 2.0,
        );
        proj * Mat4::look_at_rh(eye, self.target, Vec3::Y)
    }

    fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let dir = self.eye_dir();
        let right = Vec3::Y.cross(dir).normalize_or_zero();
        let up = dir.cross(right);
        let scale = 2.0 * self.distance * 20f32.to_radians().tan() / height.max(1.0);
        self.target += (-right * dx + up * dy) * scale;
    }
}

struct Gpu {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    pass: PreviewPass,
    scene: GpuScene,
    depth: wgpu::TextureView,
    live: Option<Live>,
}

/// The runtime compositor over the same model (built on first use of L).
struct Live {
    runtime: aobake_runtime::Runtime,
    ao: wgpu::TextureView,
    size: (u32, u32),
}

impl Live {
    fn new(g: &Gpu, model: &PreviewScene, delta: f32) -> Result<Self, String> {
        let diagonal = (model.bounds.1 - model.bounds.0).length();
        let options = aobake_runtime::RuntimeOptions {
            max_distance: delta,
            epsilon_size: diagonal,
            color_format: g.config.format,
            ..Default::default()
        };
        let mut runtime = aobake_runtime::Runtime::new(&g.device, &g.queue, &options)
            .map_err(|e| e.to_string())?;
        for m in &model.meshes {
            let positions: Vec<[f32; 3]> = m.vertices.iter().map(|v| v.position).collect();
            let normals: Vec<[f32; 3]> = m.vertices.iter().map(|v| v.normal).collect();
            let uvs: Vec<[f32; 2]> = m.vertices.iter().map(|v| v.uv).collect();
            let mesh = runtime
                .add_mesh(
                    &g.device,
                    &aobake_runtime::MeshData {
                        positions: &positions,
                        normals: &normals,
                        uvs: &uvs,
                        indices: &m.indices,
                    },
                )
                .map_err(|e| e.to_string())?;
            // A primitive without a map is dynamic: all of its occlusion is live.
            let map = match &m.ao {
                Some(a) => {
                    let texels: Vec<f32> = a.texels.iter().map(|&t| t as f32 / 255.0).collect();
                    Some(
                        runtime
                            .add_map(
                                &g.device,
                                &g.queue,
                                &aobake_runtime::MapData {
                                    texels: &texels,
                                    width: a.width,
                                    height: a.height,
                                    max_distance: None,
                                },
                            )
                            .map_err(|e| e.to_string())?,
                    )
                }
                None => None,
            };
            runtime.add_instance(aobake_runtime::Instance {
                mesh,
                transform: Mat4::IDENTITY,
                map,
            });
        }
        let size = (g.config.width, g.config.height);
        Ok(Live {
            runtime,
            ao: Self::ao_target(&g.device, size),
            size,
        })
    }

    fn ao_target(device: &wgpu::Device, size: (u32, u32)) -> wgpu::TextureView {
        attachment_2d(
            device,
            "aobake::view::live_ao",
            size,
            aobake_runtime::AO_FORMAT,
        )
        .create_view(&Default::default())
    }
}

struct App {
    model: PreviewScene,
    title: String,
    live: bool,
    path: PathBuf,
    options: ViewOptions,
    view: PreviewView,
    orbit: Orbit,
    gpu: Option<Gpu>,
    error: Option<ViewError>,
    frames: u32,
    drag: Option<MouseButton>,
    cursor: Option<(f64, f64)>,
}

impl App {
    fn init(&mut self, el: &ActiveEventLoop) -> Result<Gpu, ViewError> {
        let werr = |e: String| ViewError::Window(e);
        let name = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned());
        let attrs = Window::default_attributes()
            .with_title(format!("aobake view: {}", name.unwrap_or_default()))
            .with_inner_size(winit::dpi::PhysicalSize::new(
                self.options.size.0,
                self.options.size.1,
            ));
        let window = Arc::new(el.create_window(attrs).map_err(|e| werr(e.to_string()))?);
        let instance = wgpu::Instance::new({
            let mut d = wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(
                el.owned_display_handle(),
            ));
            d.backends = aobake_shaders::gpu::backends_from_env();
            d
        });
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| werr(format!("surface: {e}")))?;
        let gpu = aobake_shaders::gpu::request_device(
            &instance,
            &aobake_shaders::gpu::DeviceRequest {
                label: "aobake::view::device",
                preference: aobake_shaders::gpu::AdapterPreference::HardwareFirst,
                required_features: wgpu::Features::empty(),
                optional_features: aobake_runtime::optional_features(),
                compatible_surface: Some(&surface),
            },
        )
        .map_err(|e| werr(format!("no gpu device can present to this window: {e}")))?;
        let (adapter, device, queue) = (gpu.adapter, gpu.device, gpu.queue);
        let caps = surface.get_capabilities(&adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| werr("the surface offers no format".into()))?;
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
        };
        surface.configure(&device, &config);
        let pass = PreviewPass::with_format(&device, format);
        let scene = pass.upload(&device, &queue, &self.model);
        let depth = depth_view(&device, &config);
        log::info!("viewer on {:?}", adapter.get_info().name);
        Ok(Gpu {
            window,
            surface,
            device,
            queue,
            config,
            pass,
            scene,
            depth,
            live: None,
        })
    }

    /// Switches the runtime compositor on or off (building it the first time).
    fn toggle_live(&mut self) {
        let Some(g) = &mut self.gpu else { return };
        if g.live.is_some() {
            self.live = !self.live;
        } else {
            let diagonal = (self.model.bounds.1 - self.model.bounds.0).length();
            let delta = self.options.max_distance.unwrap_or_else(|| {
                // The bake's default, resolved the way the bake resolves it.
                crate::MaxDistance::DEFAULT
                    .resolve(diagonal)
                    .ok()
                    .and_then(crate::Delta::finite)
                    .unwrap_or(diagonal)
            });
            match Live::new(g, &self.model, delta) {
                Ok(l) => {
                    g.live = Some(l);
                    self.live = true;
                }
                Err(e) => log::error!("live inter-object AOV is unavailable: {e}"),
            }
        }
        let mode = if self.live {
            "runtime compositor (L)"
        } else {
            "preview"
        };
        g.window
            .set_title(&format!("aobake view: {} [{mode}]", self.title));
    }

    fn redraw(&mut self, el: &ActiveEventLoop) {
        let Some(g) = &mut self.gpu else { return };
        let frame = match g.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                g.surface.configure(&g.device, &g.config);
                g.window.request_redraw();
                return;
            }
            other => {
                self.error = Some(ViewError::Window(format!("surface: {other:?}")));
                el.exit();
                return;
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let mut encoder = g
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("aobake::view::encoder"),
            });
        let aspect = g.config.width as f32 / g.config.height.max(1) as f32;
        match (&mut g.live, self.live) {
            (Some(live), true) => {
                let (w, h) = (g.config.width, g.config.height);
                if live.size != (w, h) {
                    live.ao = Live::ao_target(&g.device, (w, h));
                    live.size = (w, h);
                }
                let o = &self.orbit;
                let eye = o.target + o.eye_dir() * o.distance;
                let near = (o.distance - o.radius * 1.5).max(o.distance * 0.001);
                let fov = 40f32.to_radians();
                let camera =
                    aobake_runtime::Camera::look_at(eye, o.target, Vec3::Y, fov, aspect, near);
                let targets = aobake_runtime::Targets {
                    ao: &live.ao,
                    color: &view,
                    width: w,
                    height: h,
                };
                let r = live
                    .runtime
                    .render(&g.device, &g.queue, &mut encoder, &camera, &targets);
                if let Err(e) = r {
                    self.error = Some(ViewError::Window(format!("runtime compositor: {e}")));
                    el.exit();
                    return;
                }
            }
            _ => g.pass.encode(
                &g.queue,
                &mut encoder,
                &g.scene,
                self.orbit.view_proj(aspect),
                self.view,
                &view,
                &g.depth,
            ),
        }
        g.queue.submit([encoder.finish()]);
        g.queue.present(frame);
        self.frames += 1;
        if self.options.frames.is_some_and(|n| self.frames >= n) {
            el.exit();
        } else if self.options.frames.is_some() {
            g.window.request_redraw();
        }
    }
}

fn depth_view(device: &wgpu::Device, c: &wgpu::SurfaceConfiguration) -> wgpu::TextureView {
    attachment_2d(device, "aobake::view::depth", (c.width, c.height), DEPTH)
        .create_view(&Default::default())
}

impl ApplicationHandler for App {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.gpu.is_some() {
            return;
        }
        match self.init(el) {
            Ok(g) => {
                g.window.request_redraw();
                self.gpu = Some(g);
                if self.options.live {
                    self.toggle_live();
                    if !self.live {
                        self.error = Some(ViewError::Window(
                            "the runtime compositor could not start (see the log)".into(),
                        ));
                        el.exit();
                    }
                }
            }
            Err(e) => {
                self.error = Some(e);
                el.exit();
            }
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let mut changed = false;
        match event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::RedrawRequested => self.redraw(el),
            WindowEvent::Resized(s) => {
                if let Some(g) = &mut self.gpu {
                    g.config.width = s.width.max(1);
                    g.config.height = s.height.max(1);
                    g.surface.configure(&g.device, &g.config);
                    g.depth = depth_view(&g.device, &g.config);
                    changed = true;
                }
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                match event.logical_key.as_ref() {
                    Key::Named(NamedKey::Escape) => el.exit(),
                    Key::Character(c) => match c {
                        "q" | "Q" => el.exit(),
                        "1" => self.view = PreviewView::Ao,
                        "2" => self.view = PreviewView::Lit,
                        "3" => self.view = PreviewView::LitNoAo,
                        "4" => self.view = PreviewView::Charts,
                        "5" => self.view = PreviewView::Uv,
                        "6" => self.view = PreviewView::Bent,
                        "r" | "R" => self.orbit = Orbit::fit(self.model.bounds),
                        "l" | "L" => self.toggle_live(),
                        _ => {}
                    },
                    _ => {}
                }
                changed = true;
            }
            WindowEvent::MouseInput { state, button, .. } => {
                self.drag = (state == ElementState::Pressed).then_some(button);
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (x, y) = (position.x, position.y);
                if let (Some(b), Some((px, py))) = (self.drag, self.cursor) {
                    let (dx, dy) = ((x - px) as f32, (y - py) as f32);
                    match b {
                        MouseButton::Left => {
                            self.orbit.yaw -= dx * 0.008;
                            self.orbit.pitch = (self.orbit.pitch + dy * 0.008).clamp(-1.5, 1.5);
                        }
                        _ => {
                            let h = self.gpu.as_ref().map_or(1.0, |g| g.config.height as f32);
                            self.orbit.pan(dx, dy, h);
                        }
                    }
                    changed = true;
                }
                self.cursor = Some((x, y));
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.orbit.distance =
                    (self.orbit.distance * 0.9f32.powf(steps)).max(self.orbit.radius * 0.05);
                changed = true;
            }
            _ => {}
        }
        if changed {
            if let Some(g) = &self.gpu {
                g.window.request_redraw();
            }
        }
    }
}

/// Opens the viewer on `path` and runs until the window closes (or
/// `options.frames` frames were shown). Returns the number of frames drawn.
pub fn run(path: &Path, options: ViewOptions) -> Result<u32, ViewError> {
    #[cfg(all(unix, not(target_os = "macos")))]
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        return Err(ViewError::NoDisplay(
            "neither DISPLAY nor WAYLAND_DISPLAY is set".into(),
        ));
    }
    let model = super::load(path)?;
    let event_loop = EventLoop::new().map_err(|e| ViewError::NoDisplay(e.to_string()))?;
    let mut app = App {
        title: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        live: false,
        orbit: Orbit::fit(model.bounds),
        model,
        path: path.to_path_buf(),
        view: options.view,
        options,
        gpu: None,
        error: None,
        frames: 0,
        drag: None,
        cursor: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| ViewError::Window(e.to_string()))?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(app.frames),
    }
}
