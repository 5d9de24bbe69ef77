//! The window: winit events, the wgpu surface, egui panels drawn through egui-wgpu, and the
//! view (the session's last frame as a texture) with the mouse mapped onto the orbit. A script
//! runs one step per frame through the same handlers.

use crate::orbit::Preset;
use crate::params::{self, Value};
use crate::script::{self, Button, FrameRecord, Report, Step, StepResult};
use crate::session::{self, Action, PipelineOrigin, Session};
use crate::watch::Watcher;
use anyhow::{Context, Result, anyhow};
use egui::{Color32, ColorImage, TextureHandle, TextureOptions};
use lightprop_gpu::{AdapterChoice, GpuContext};
use lightprop_renderer::EMBEDDED_PIPELINES;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Window, WindowId};

/// Degrees the view turns per point dragged.
const ORBIT_DEG_PER_POINT: f32 = 0.4;
/// The side panel's width, points.
const PANEL_WIDTH: f32 = 340.0;

/// What `lightprop view` was asked for.
#[derive(Clone, Debug)]
pub struct ViewOptions {
    pub scene: Option<PathBuf>,
    pub pipeline: Option<String>,
    /// The view's size in pixels (the window adds the side panel).
    pub size: (u32, u32),
    pub adapter: AdapterChoice,
    /// Steps to run, one per frame; the window closes after the last.
    pub script: Option<PathBuf>,
    /// Where to write the script's report (JSON).
    pub report: Option<PathBuf>,
    /// Screenshots and captures replace existing files.
    pub force: bool,
}

/// Opens the viewer and runs it until the window closes (or the script ends).
pub fn run(options: ViewOptions) -> Result<()> {
    let steps = match &options.script {
        Some(p) => Some(script::load(p)?),
        None => None,
    };
    let event_loop = EventLoop::new().map_err(|e| {
        anyhow!(
            "cannot open a window ({e}): `lightprop view` needs a display (X11 or Wayland; \
             on a headless machine run it under `xvfb-run`)"
        )
    })?;
    let mut app = App {
        options,
        steps: steps.map(|s| ScriptRun {
            steps: s,
            next: 0,
            pending: None,
            report: Report::default(),
        }),
        view: None,
        fatal: None,
    };
    event_loop
        .run_app(&mut app)
        .context("the viewer's event loop")?;
    if let Some(e) = app.fatal {
        return Err(e);
    }
    if let Some(run) = &app.steps {
        if let Some(path) = &app.options.report {
            let text = serde_json::to_string_pretty(&run.report)?;
            lightprop_io::write_atomic(path, true, |w| w.write_all(text.as_bytes()))?;
        }
        if !run.report.ok {
            let failed: Vec<String> = run
                .report
                .steps
                .iter()
                .filter(|s| !s.ok)
                .map(|s| {
                    format!(
                        "step {} ({}): {}",
                        s.step,
                        s.what,
                        s.message.as_deref().unwrap_or("failed")
                    )
                })
                .collect();
            anyhow::bail!("the script failed:\n  {}", failed.join("\n  "));
        }
    }
    Ok(())
}

struct ScriptRun {
    steps: Vec<Step>,
    next: usize,
    /// The step running over several frames: its index, start, and what it waits for.
    pending: Option<(usize, Instant, Pending)>,
    report: Report,
}

enum Pending {
    Frames(u32),
    Settle,
    Reload(Duration),
    /// The first frame after the step, for its latency.
    Frame,
}

/// What the panels asked for this frame, applied after the UI pass.
#[derive(Default)]
struct Requests {
    actions: Vec<Action>,
    drag: Option<(f32, f32, Button)>,
    scroll: f32,
    pipeline_text: Option<String>,
    screenshot: bool,
}

struct View {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    egui: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    session: Session,
    texture: Option<TextureHandle>,
    /// Whether the frame shown is out of date.
    dirty: bool,
    watcher: Option<Watcher>,
    /// The pipeline file `watcher` watches (it follows the pipeline picked).
    watched: Option<PathBuf>,
    ui: UiState,
    last_present: Option<Instant>,
    frames: usize,
}

/// The panels' own state: the light picked, text being typed, enum menus asked for.
struct UiState {
    light: usize,
    volume: usize,
    pipeline_path: String,
    screenshot_path: String,
    screenshot_size: (u32, u32),
    /// Variants of an enum literal, by pipeline text and byte offset.
    variants: HashMap<(u64, usize), Option<Vec<String>>>,
    histogram: HashMap<usize, Vec<f32>>,
}

struct App {
    options: ViewOptions,
    steps: Option<ScriptRun>,
    view: Option<View>,
    fatal: Option<anyhow::Error>,
}

impl App {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<View> {
        let (w, h) = self.options.size;
        let attributes = Window::default_attributes()
            .with_title("lightprop view")
            .with_inner_size(winit::dpi::PhysicalSize::new(
                w + PANEL_WIDTH as u32 + 80,
                h.max(640),
            ));
        let window = Arc::new(event_loop.create_window(attributes)?);
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(event_loop.owned_display_handle()),
            ));
        let surface = instance
            .create_surface(window.clone())
            .context("creating the window's surface")?;
        let gpu = GpuContext::with_instance(instance, &self.options.adapter, Some(&surface))?;
        let size = window.inner_size();
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = egui_wgpu::preferred_framebuffer_format(&caps.formats)
            .map_err(|e| anyhow!("the window offers no format egui can draw to: {e:?}"))?;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        let egui = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        let session = Session::new(
            gpu,
            self.options.scene.clone(),
            self.options.pipeline.as_deref(),
            self.options.size,
        )?;
        let watched = pipeline_file(&session);
        let watcher = watch(&session, watched.as_deref());
        if let Some(run) = &mut self.steps {
            run.report.adapter = session.gpu.describe();
        }
        Ok(View {
            window,
            surface,
            config,
            egui,
            egui_state,
            egui_renderer,
            ui: UiState {
                light: 0,
                volume: 0,
                pipeline_path: String::new(),
                screenshot_path: "lightprop-view.png".into(),
                screenshot_size: session.size,
                variants: HashMap::new(),
                histogram: HashMap::new(),
            },
            session,
            texture: None,
            dirty: true,
            watcher,
            watched,
            last_present: None,
            frames: 0,
        })
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.view.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(v) => {
                v.window.request_redraw();
                self.view = Some(v);
            }
            Err(e) => {
                self.fatal = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(view) = &mut self.view else {
            return;
        };
        let response = view.egui_state.on_window_event(&view.window, &event);
        if response.repaint {
            view.window.request_redraw();
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                view.config.width = size.width.max(1);
                view.config.height = size.height.max(1);
                view.surface
                    .configure(&view.session.gpu.device, &view.config);
                view.window.request_redraw();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fatal = Some(e);
                    event_loop.exit();
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(view) = &mut self.view else {
            return;
        };
        let want = pipeline_file(&view.session);
        if want != view.watched {
            view.watcher = watch(&view.session, want.as_deref());
            view.watched = want;
        }
        if let Some(w) = &view.watcher {
            let (scene, pipeline) = w.changed();
            if scene {
                let _ = view.session.reload_scene();
                view.ui.histogram.clear();
                view.dirty = true;
            }
            if pipeline {
                let _ = view.session.reload_pipeline();
                view.dirty = true;
            }
            if scene || pipeline {
                w.mark_reloaded();
            }
        }
        let busy = view.dirty || view.session.moving() || self.steps.is_some();
        if busy {
            view.window.request_redraw();
            event_loop.set_control_flow(ControlFlow::Poll);
        } else {
            event_loop.set_control_flow(ControlFlow::WaitUntil(
                Instant::now() + Duration::from_millis(100),
            ));
        }
    }
}

/// The pipeline file the session renders, if it came from one.
fn pipeline_file(session: &Session) -> Option<PathBuf> {
    match &session.pipeline_origin {
        PipelineOrigin::File(p) => Some(p.clone()),
        _ => None,
    }
}

/// A watcher of the session's scene file and `pipeline`, or none (with a warning) when the
/// platform refuses one: the viewer works on without live reload.
fn watch(session: &Session, pipeline: Option<&std::path::Path>) -> Option<Watcher> {
    match Watcher::new(session.scene_path.as_deref(), pipeline) {
        Ok(w) => Some(w),
        Err(e) => {
            log::warn!("live reload is off: {e:#}");
            None
        }
    }
}

impl App {
    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let Some(view) = &mut self.view else {
            return Ok(());
        };
        let mut requests = Requests::default();
        // A script step acts before the UI pass, as input would.
        if let Some(run) = &mut self.steps
            && !step(run, view, &mut requests, self.options.force)
        {
            run.report.ok = run.report.steps.iter().all(|s| s.ok);
            event_loop.exit();
            return Ok(());
        }
        let input = view.egui_state.take_egui_input(&view.window);
        let egui = view.egui.clone();
        let output = egui.run_ui(input, |ui| panels(ui, view, &mut requests));
        view.egui_state
            .handle_platform_output(&view.window, output.platform_output);
        apply(view, requests, self.options.force);
        let was_moving = view.frame_is_coarse();
        if view.dirty || view.session.moving() || was_moving {
            let _ = view.session.render();
            view.dirty = false;
            if let Some(f) = &view.session.frame {
                let img = &f.output.display;
                let image = ColorImage::from_rgba_unmultiplied(
                    [img.width() as usize, img.height() as usize],
                    img.as_raw(),
                );
                match &mut view.texture {
                    Some(t) => t.set(image, TextureOptions::LINEAR),
                    None => {
                        view.texture = Some(view.egui.load_texture(
                            "view",
                            image,
                            TextureOptions::LINEAR,
                        ))
                    }
                }
            }
        }
        paint(
            view,
            output.textures_delta,
            output.shapes,
            output.pixels_per_point,
        )?;
        let now = Instant::now();
        let interval = view
            .last_present
            .map_or(0.0, |t| now.duration_since(t).as_secs_f64() * 1e3);
        view.last_present = Some(now);
        view.frames += 1;
        if view.frames == 1 {
            // After the first frame is on screen: the coarse twin, so the first drag is quick.
            if let Err(e) = view.session.prewarm() {
                log::warn!("preparing the coarse pipeline: {e:#}");
            }
        }
        if let (Some(run), Some(f)) = (&mut self.steps, &view.session.frame) {
            run.report.frames.push(FrameRecord {
                index: view.frames,
                render_ms: f.wall_ms,
                interval_ms: interval,
                coarse: f.coarse,
                size: (f.output.hdr.width, f.output.hdr.height),
                slices: f.output.regions.slices.len(),
                rss_kib: session::rss_kib(),
            });
        }
        Ok(())
    }
}

impl View {
    fn frame_is_coarse(&self) -> bool {
        self.session.frame.as_ref().is_some_and(|f| f.coarse)
    }
}

/// Runs the script's next step (or goes on with the one pending). False once it has ended.
fn step(run: &mut ScriptRun, view: &mut View, requests: &mut Requests, force: bool) -> bool {
    if let Some((i, started, pending)) = &mut run.pending {
        let done = match pending {
            Pending::Frames(n) => {
                *n = n.saturating_sub(1);
                view.dirty = true;
                *n == 0
            }
            Pending::Settle => !view.session.moving() && !view.frame_is_coarse(),
            Pending::Reload(limit) => {
                let reloaded = view.watcher.as_ref().is_some_and(|w| w.take_reloaded());
                if !reloaded && started.elapsed() > *limit {
                    run.report.steps[*i].ok = false;
                    run.report.steps[*i].message =
                        Some(format!("no reload within {:.1} s", limit.as_secs_f32()));
                }
                reloaded || started.elapsed() > *limit
            }
            Pending::Frame => true,
        };
        if done {
            run.report.steps[*i].to_frame_ms = Some(started.elapsed().as_secs_f64() * 1e3);
            run.pending = None;
        }
        return true;
    }
    let Some(s) = run.steps.get(run.next).cloned() else {
        return false;
    };
    let i = run.next;
    run.next += 1;
    let started = Instant::now();
    let mut result = StepResult {
        step: i,
        what: format!("{s:?}"),
        ok: true,
        message: None,
        to_frame_ms: None,
    };
    let mut pending = Some(Pending::Frame);
    let outcome: Result<()> = match s {
        Step::Do(a) => {
            requests.actions.push(a);
            Ok(())
        }
        Step::Drag { dx, dy, button } => {
            requests.drag = Some((dx, dy, button));
            Ok(())
        }
        Step::Scroll(d) => {
            requests.scroll = d;
            Ok(())
        }
        Step::Frames(n) => {
            pending = Some(Pending::Frames(n.max(1)));
            Ok(())
        }
        Step::Settle => {
            pending = Some(Pending::Settle);
            Ok(())
        }
        Step::Screenshot { path, size } => {
            let size = size.unwrap_or(view.session.size);
            view.session.screenshot(&path, size, force)
        }
        Step::Capture { path } => view.session.capture(&path, force),
        Step::WriteFile { path, text } => {
            lightprop_io::write_atomic(&path, true, |w| w.write_all(text.as_bytes()))
                .map_err(Into::into)
        }
        Step::WaitReload(secs) => {
            pending = Some(Pending::Reload(Duration::from_secs_f32(
                secs.clamp(0.0, 600.0),
            )));
            Ok(())
        }
        Step::ExpectError(want) => match &view.session.error {
            Some(e) if e.contains(&want) => {
                result.message = Some(e.clone());
                Ok(())
            }
            Some(e) => Err(anyhow!("the error shown is `{e}`, without `{want}`")),
            None => Err(anyhow!("no error is shown; expected one with `{want}`")),
        },
        Step::ExpectNoError => match &view.session.error {
            Some(e) => Err(anyhow!("an error is shown: {e}")),
            None => Ok(()),
        },
    };
    if let Err(e) = outcome {
        result.ok = false;
        result.message = Some(format!("{e:#}"));
    }
    run.report.steps.push(result);
    run.pending = pending.map(|p| (i, started, p));
    true
}

/// Applies what the panels (or the script) asked for.
fn apply(view: &mut View, requests: Requests, force: bool) {
    let s = &mut view.session;
    let mut actions = requests.actions;
    if let Some((dx, dy, button)) = requests.drag {
        actions.push(drag_action(dx, dy, button, s.size));
    }
    if requests.scroll != 0.0 {
        actions.push(Action::Zoom((-requests.scroll * 0.002).exp()));
    }
    for a in &actions {
        let _ = s.apply(a);
        view.dirty = true;
    }
    if let Some(text) = requests.pipeline_text {
        let name = s.pipeline_name().to_owned();
        match s.use_text(&name, &text) {
            Ok(()) => {
                s.pipeline_origin = PipelineOrigin::Edited;
                s.error = None;
            }
            Err(e) => s.error = Some(format!("{e:#}")),
        }
        view.ui.variants.clear();
        view.dirty = true;
    }
    if requests.screenshot {
        let path = PathBuf::from(&view.ui.screenshot_path);
        match s.screenshot(&path, view.ui.screenshot_size, force) {
            Ok(()) => s.error = None,
            Err(e) => s.error = Some(format!("screenshot: {e:#}")),
        }
    }
}

/// The action a drag over the view makes: primary orbits, the others pan.
fn drag_action(dx: f32, dy: f32, button: Button, view: (u32, u32)) -> Action {
    match button {
        Button::Primary => Action::Orbit(-dx * ORBIT_DEG_PER_POINT, dy * ORBIT_DEG_PER_POINT),
        Button::Secondary | Button::Middle => {
            let half = view.1.max(1) as f32 * 0.5;
            Action::Pan(-dx / half, dy / half)
        }
    }
}

fn paint(
    view: &mut View,
    textures: egui::TexturesDelta,
    shapes: Vec<egui::epaint::ClippedShape>,
    pixels_per_point: f32,
) -> Result<()> {
    let gpu = &view.session.gpu;
    let frame = match view.surface.get_current_texture() {
        wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
        wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
            view.surface.configure(&gpu.device, &view.config);
            return Ok(());
        }
        _ => return Ok(()),
    };
    let target = frame.texture.create_view(&Default::default());
    let screen = egui_wgpu::ScreenDescriptor {
        size_in_pixels: [view.config.width, view.config.height],
        pixels_per_point,
    };
    let jobs = view.egui.tessellate(shapes, pixels_per_point);
    for (id, deltas) in &textures.set {
        for delta in deltas {
            view.egui_renderer
                .update_texture(&gpu.device, &gpu.queue, *id, delta);
        }
    }
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("viewer ui"),
        });
    let extra =
        view.egui_renderer
            .update_buffers(&gpu.device, &gpu.queue, &mut encoder, &jobs, &screen);
    {
        let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("viewer ui"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target,
                resolve_target: None,
                depth_slice: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let mut pass = pass.forget_lifetime();
        view.egui_renderer.render(&mut pass, &jobs, &screen);
    }
    gpu.queue
        .submit(extra.into_iter().chain(std::iter::once(encoder.finish())));
    view.window.pre_present_notify();
    gpu.queue.present(frame);
    for id in &textures.free {
        view.egui_renderer.free_texture(id);
    }
    Ok(())
}

fn text_hash(s: &str) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    s.hash(&mut h);
    h.finish()
}

/// The panels and the view.
fn panels(ui: &mut egui::Ui, view: &mut View, requests: &mut Requests) {
    if let Some(e) = view.session.error.clone() {
        egui::Panel::top("error").show(ui, |ui| {
            ui.colored_label(Color32::from_rgb(255, 110, 100), e);
            ui.label("The last good frame is shown; fix the input to go on.");
        });
    }
    egui::Panel::right("controls")
        .default_size(PANEL_WIDTH)
        .resizable(true)
        .show(ui, |ui| {
            egui::ScrollArea::vertical()
                .auto_shrink(false)
                .show(ui, |ui| {
                    camera_panel(ui, view, requests);
                    lights_panel(ui, view, requests);
                    transfer_panel(ui, view, requests);
                    pipeline_panel(ui, view, requests);
                    costs_panel(ui, view);
                });
        });
    egui::CentralPanel::default().show(ui, |ui| {
        let Some(tex) = &view.texture else {
            ui.label("rendering the first frame…");
            return;
        };
        // The frame fitted into the space beside the panels, its aspect kept.
        let (w, h) = view.session.size;
        let room = ui.available_size();
        let fit = (room.x / w as f32).min(room.y / h as f32).max(0.05);
        let image = egui::Image::new((tex.id(), egui::vec2(w as f32 * fit, h as f32 * fit)))
            .sense(egui::Sense::click_and_drag());
        let r = ui.add(image);
        let d = r.drag_delta();
        if d != egui::Vec2::ZERO {
            let button = if r.dragged_by(egui::PointerButton::Primary) {
                Button::Primary
            } else if r.dragged_by(egui::PointerButton::Middle) {
                Button::Middle
            } else {
                Button::Secondary
            };
            // In points of the frame as rendered, whatever it is scaled to on screen.
            requests.drag = Some((d.x / fit, d.y / fit, button));
        }
        if r.hovered() {
            let s = ui.input(|i| i.smooth_scroll_delta.y);
            if s != 0.0 {
                requests.scroll = s;
            }
        }
        if r.double_clicked() {
            requests.actions.push(Action::Fit);
        }
    });
    // Keyboard presets, unless a text field has the keys.
    if !ui.ctx().egui_wants_keyboard_input() {
        use egui::Key;
        let keys = [
            (Key::Num0, Preset::Scene),
            (Key::Num1, Preset::Front),
            (Key::Num2, Preset::Back),
            (Key::Num3, Preset::Left),
            (Key::Num4, Preset::Right),
            (Key::Num5, Preset::Top),
            (Key::Num6, Preset::Bottom),
        ];
        ui.input(|i| {
            for (k, p) in keys {
                if i.key_pressed(k) {
                    requests.actions.push(Action::Preset(p));
                }
            }
            if i.key_pressed(Key::F) {
                requests.actions.push(Action::Fit);
            }
        });
    }
}

fn camera_panel(ui: &mut egui::Ui, view: &mut View, requests: &mut Requests) {
    egui::CollapsingHeader::new("Camera")
        .default_open(true)
        .show(ui, |ui| {
            let o = &view.session.orbit;
            ui.label(format!(
                "yaw {:.1}°  pitch {:.1}°  distance {:.3}",
                o.yaw, o.pitch, o.distance
            ));
            ui.add(
                egui::Label::new(
                    "drag: orbit · right/middle drag: pan · wheel: zoom · double click or F: fit",
                )
                .wrap(),
            );
            ui.horizontal_wrapped(|ui| {
                for (label, p) in [
                    ("0 scene", Preset::Scene),
                    ("1 front", Preset::Front),
                    ("2 back", Preset::Back),
                    ("3 left", Preset::Left),
                    ("4 right", Preset::Right),
                    ("5 top", Preset::Top),
                    ("6 bottom", Preset::Bottom),
                ] {
                    if ui.button(label).clicked() {
                        requests.actions.push(Action::Preset(p));
                    }
                }
                if ui.button("fit").clicked() {
                    requests.actions.push(Action::Fit);
                }
            });
            ui.checkbox(&mut view.session.progressive, "progressive")
                .on_hover_text("half the slices at half the size while the view moves");
            ui.horizontal(|ui| {
                ui.label("screenshot");
                ui.text_edit_singleline(&mut view.ui.screenshot_path);
            });
            ui.horizontal(|ui| {
                ui.add(egui::DragValue::new(&mut view.ui.screenshot_size.0).range(16..=8192));
                ui.label("×");
                ui.add(egui::DragValue::new(&mut view.ui.screenshot_size.1).range(16..=8192));
                if ui.button("write").clicked() {
                    requests.screenshot = true;
                }
            });
        });
}

/// A menu of `field[0]` to `field[n - 1]` (n > 0) labelled `label`; `pick` is kept below n.
fn pick_index(ui: &mut egui::Ui, label: &str, field: &str, n: usize, pick: &mut usize) -> usize {
    *pick = (*pick).min(n - 1);
    egui::ComboBox::from_label(label)
        .selected_text(format!("{field}[{pick}]"))
        .show_ui(ui, |ui| {
            for i in 0..n {
                ui.selectable_value(pick, i, format!("{field}[{i}]"));
            }
        });
    *pick
}

fn lights_panel(ui: &mut egui::Ui, view: &mut View, requests: &mut Requests) {
    let lights = view.session.renderer.scene().lights.clone();
    egui::CollapsingHeader::new(format!("Lights ({})", lights.len()))
        .default_open(true)
        .show(ui, |ui| {
            if lights.is_empty() {
                ui.label("the scene has no light");
                return;
            }
            let index = pick_index(ui, "light", "lights", lights.len(), &mut view.ui.light);
            let l = &lights[index];
            if let Some(d) = session::light_direction(l) {
                let d = d.normalize_or(glam::Vec3::NEG_Y);
                let mut azimuth = d.z.atan2(d.x).to_degrees();
                let mut elevation = (-d.y).clamp(-1.0, 1.0).asin().to_degrees();
                let a = ui.add(egui::Slider::new(&mut azimuth, -180.0..=180.0).text("azimuth°"));
                let e = ui
                    .add(egui::Slider::new(&mut elevation, -89.9..=89.9).text("elevation° (down)"));
                if a.changed() || e.changed() {
                    let (sa, ca) = azimuth.to_radians().sin_cos();
                    let (se, ce) = elevation.to_radians().sin_cos();
                    requests.actions.push(Action::Light {
                        index,
                        direction: Some(glam::Vec3::new(ca * ce, -se, sa * ce)),
                        position: None,
                        scale: None,
                    });
                }
            }
            if let Some(mut p) = session::light_position(l) {
                ui.horizontal(|ui| {
                    ui.label("position");
                    let mut changed = false;
                    for c in [&mut p.x, &mut p.y, &mut p.z] {
                        changed |= ui.add(egui::DragValue::new(c).speed(0.01)).changed();
                    }
                    if changed {
                        requests.actions.push(Action::Light {
                            index,
                            direction: None,
                            position: Some(p),
                            scale: None,
                        });
                    }
                });
            }
            let power = l.color().max_element();
            let mut new = power;
            if ui
                .add(
                    egui::DragValue::new(&mut new)
                        .speed((power * 0.01).max(1e-3))
                        .range(0.0..=1e9)
                        .prefix("power "),
                )
                .changed()
                && power > 0.0
            {
                requests.actions.push(Action::Light {
                    index,
                    direction: None,
                    position: None,
                    scale: Some(new / power),
                });
            }
        });
}

/// 64 bins of the volume's normalized densities (sampled on a 48³ lattice), peak 1.
fn histogram(session: &Session, volume: usize) -> Vec<f32> {
    let mut bins = vec![0.0f32; 64];
    let Some(v) = session.renderer.medium().volumes.get(volume) else {
        return bins;
    };
    let n = 48;
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = glam::Vec3::new(x as f32, y as f32, z as f32) / (n - 1) as f32;
                let rho = v.grid.sample(p);
                let (lo, hi) = v.window;
                let t = ((rho - lo) / (hi - lo).max(1e-12)).clamp(0.0, 1.0);
                bins[((t * 63.0).round() as usize).min(63)] += 1.0;
            }
        }
    }
    // Log counts, so the few dense voxels show beside the many empty ones.
    let logs: Vec<f32> = bins.iter().map(|c| (1.0 + c).ln()).collect();
    let peak = logs.iter().copied().fold(0.0f32, f32::max).max(1e-6);
    logs.into_iter().map(|l| l / peak).collect()
}

fn transfer_panel(ui: &mut egui::Ui, view: &mut View, requests: &mut Requests) {
    let volumes = view.session.renderer.scene().volumes.len();
    egui::CollapsingHeader::new(format!("Transfer function ({volumes} volume(s))"))
        .default_open(true)
        .show(ui, |ui| {
            if volumes == 0 {
                ui.label("the scene has no volume");
                return;
            }
            let index = pick_index(ui, "volume", "volumes", volumes, &mut view.ui.volume);
            let mut tf = view.session.renderer.scene().volumes[index]
                .transfer
                .clone();
            let bins = view
                .ui
                .histogram
                .entry(index)
                .or_insert_with(|| histogram(&view.session, index))
                .clone();
            // The histogram with the extinction curve over it.
            let (rect, _) = ui
                .allocate_exact_size(egui::vec2(ui.available_width(), 90.0), egui::Sense::hover());
            let painter = ui.painter_at(rect);
            painter.rect_filled(rect, 2.0, Color32::from_gray(30));
            let bw = rect.width() / bins.len() as f32;
            for (i, b) in bins.iter().enumerate() {
                let x = rect.left() + i as f32 * bw;
                painter.rect_filled(
                    egui::Rect::from_min_max(
                        egui::pos2(x, rect.bottom() - b * rect.height()),
                        egui::pos2(x + bw, rect.bottom()),
                    ),
                    0.0,
                    Color32::from_gray(90),
                );
            }
            let peak = tf
                .extinction
                .iter()
                .map(|p| p.1)
                .fold(0.0f32, f32::max)
                .max(1e-6);
            let pts: Vec<egui::Pos2> = (0..=64)
                .map(|i| {
                    let rho = i as f32 / 64.0;
                    let e = tf.sigma_t(rho) / tf.density_scale.max(1e-12) / peak;
                    egui::pos2(
                        rect.left() + rho * rect.width(),
                        rect.bottom() - e.clamp(0.0, 1.0) * rect.height(),
                    )
                })
                .collect();
            painter.add(egui::Shape::line(
                pts,
                egui::Stroke::new(1.5, Color32::from_rgb(255, 190, 80)),
            ));
            let mut changed = false;
            let speed = (tf.density_scale * 0.01).max(1e-3);
            changed |= ui
                .add(
                    egui::DragValue::new(&mut tf.density_scale)
                        .speed(speed)
                        .range(0.0..=1e6)
                        .prefix("density scale "),
                )
                .changed();
            ui.label("extinction (density, value)");
            let mut remove = None;
            for (i, (k, v)) in tf.extinction.iter_mut().enumerate() {
                ui.horizontal(|ui| {
                    changed |= ui
                        .add(egui::DragValue::new(k).speed(0.005).range(-1.0..=2.0))
                        .changed();
                    changed |= ui
                        .add(egui::DragValue::new(v).speed(0.01).range(0.0..=1e6))
                        .changed();
                    if ui.small_button("−").clicked() {
                        remove = Some(i);
                    }
                });
            }
            if let Some(i) = remove
                && tf.extinction.len() > 1
            {
                tf.extinction.remove(i);
                changed = true;
            }
            if ui.small_button("+ point").clicked()
                && tf.extinction.len() < lightprop_scene::MAX_TF_POINTS
            {
                let last = tf.extinction.last().copied().unwrap_or((0.0, 0.0));
                tf.extinction.push(((last.0 + 0.1).min(1.0), last.1));
                changed = true;
            }
            ui.label("albedo (density, colour)");
            for (k, a) in tf.albedo.iter_mut() {
                ui.horizontal(|ui| {
                    changed |= ui
                        .add(egui::DragValue::new(k).speed(0.005).range(-1.0..=2.0))
                        .changed();
                    let mut rgb = a.to_array();
                    if ui.color_edit_button_rgb(&mut rgb).changed() {
                        *a = glam::Vec3::from_array(rgb);
                        changed = true;
                    }
                });
            }
            if changed {
                // Keys stay ascending whatever was dragged.
                tf.extinction.sort_by(|a, b| a.0.total_cmp(&b.0));
                tf.albedo.sort_by(|a, b| a.0.total_cmp(&b.0));
                requests.actions.push(Action::Transfer {
                    volume: index,
                    transfer: tf,
                });
            }
        });
}

fn pipeline_panel(ui: &mut egui::Ui, view: &mut View, requests: &mut Requests) {
    egui::CollapsingHeader::new("Pipeline")
        .default_open(true)
        .show(ui, |ui| {
            let s = &view.session;
            ui.label(s.pipeline_name());
            let current = match &s.pipeline_origin {
                PipelineOrigin::Embedded(n) => n.clone(),
                PipelineOrigin::File(p) => p.display().to_string(),
                PipelineOrigin::Edited => "(edited)".into(),
            };
            egui::ComboBox::from_label("embedded")
                .selected_text(current)
                .show_ui(ui, |ui| {
                    for (name, _) in EMBEDDED_PIPELINES {
                        if ui.selectable_label(false, *name).clicked() {
                            requests.actions.push(Action::Pipeline((*name).to_owned()));
                        }
                    }
                });
            ui.horizontal(|ui| {
                ui.text_edit_singleline(&mut view.ui.pipeline_path);
                if ui.button("open file").clicked() && !view.ui.pipeline_path.is_empty() {
                    requests
                        .actions
                        .push(Action::Pipeline(view.ui.pipeline_path.clone()));
                }
            });
            let file = s.pipeline();
            let text = s.pipeline_text().to_owned();
            let hash = text_hash(&text);
            let all = params::params(&file.spec, &text);
            let mut node = String::new();
            for p in &all {
                if p.node != node {
                    node = p.node.clone();
                    ui.separator();
                    ui.label(egui::RichText::new(format!("{} · {}", p.node, p.kind)).strong());
                }
                let mut edited: Option<Value> = None;
                ui.horizontal(|ui| {
                    ui.label(&p.label);
                    match &p.value {
                        Value::Int(v) => {
                            let mut x = *v;
                            let r = ui.add(egui::DragValue::new(&mut x).speed(1.0));
                            if x != *v && (r.drag_stopped() || !r.dragged()) {
                                edited = Some(Value::Int(x));
                            }
                        }
                        Value::Float(v) => {
                            let mut x = *v;
                            let r = ui.add(
                                egui::DragValue::new(&mut x)
                                    .speed((v.abs() * 0.01).max(1e-3))
                                    .max_decimals(4),
                            );
                            if x != *v && (r.drag_stopped() || !r.dragged()) {
                                edited = Some(Value::Float(x));
                            }
                        }
                        Value::Bool(v) => {
                            let mut x = *v;
                            if ui.checkbox(&mut x, "").changed() {
                                edited = Some(Value::Bool(x));
                            }
                        }
                        Value::Variant { name, payload } => {
                            let options = view
                                .ui
                                .variants
                                .entry((hash, p.range.start))
                                .or_insert_with(|| {
                                    params::variants(&text, p, |t| {
                                        let f = lightprop_renderer::PipelineFile::parse(
                                            s.pipeline_name(),
                                            t,
                                        );
                                        match f {
                                            Err(e) => Some(e.to_string()),
                                            Ok(f) => lightprop_renderer::compile_pipeline(
                                                &f,
                                                (64, 64),
                                                &[],
                                            )
                                            .err()
                                            .map(|e| e.to_string()),
                                        }
                                    })
                                })
                                .clone();
                            match options {
                                Some(options) => {
                                    egui::ComboBox::from_id_salt(("variant", p.range.start))
                                        .selected_text(name)
                                        .show_ui(ui, |ui| {
                                            for o in options {
                                                if ui.selectable_label(*name == o, &o).clicked()
                                                    && *name != o
                                                {
                                                    edited = Some(Value::Variant {
                                                        name: o,
                                                        payload: *payload,
                                                    });
                                                }
                                            }
                                        });
                                }
                                None => {
                                    ui.label(name);
                                }
                            }
                        }
                    }
                });
                if let Some(v) = edited {
                    requests.pipeline_text = Some(params::edit(&text, p, &v));
                }
            }
        });
}

fn costs_panel(ui: &mut egui::Ui, view: &mut View) {
    egui::CollapsingHeader::new("Costs")
        .default_open(true)
        .show(ui, |ui| {
            let s = &view.session;
            let Some(f) = &s.frame else {
                return;
            };
            let r = &f.output.report;
            ui.label(format!(
                "{}×{}{}  ·  {} slices  ·  {:.1} MiB GPU",
                f.output.hdr.width,
                f.output.hdr.height,
                if f.coarse { " (coarse, moving)" } else { "" },
                f.output.regions.slices.len(),
                r.memory_bytes as f64 / (1 << 20) as f64
            ));
            ui.label(format!(
                "frame {:.1} ms ({:.1} fps) · graph {:.1} ms · {:?}",
                f.wall_ms,
                1e3 / f.wall_ms.max(1e-3),
                r.frame_ms,
                r.timing_source
            ));
            egui::Grid::new("timings").striped(true).show(ui, |ui| {
                ui.label("node");
                ui.label("ms");
                ui.label("runs");
                ui.end_row();
                for t in &r.timings {
                    ui.label(&t.node);
                    ui.label(format!("{:.2}", t.gpu_ms));
                    ui.label(t.invocations.to_string());
                    ui.end_row();
                }
            });
            let (rect, _) = ui
                .allocate_exact_size(egui::vec2(ui.available_width(), 60.0), egui::Sense::hover());
            let painter = ui.painter_at(rect);
            painter.rect_filled(rect, 2.0, Color32::from_gray(30));
            let peak = s.history.iter().copied().fold(1.0f64, f64::max);
            let n = s.history.len().max(2);
            let pts: Vec<egui::Pos2> = s
                .history
                .iter()
                .enumerate()
                .map(|(i, ms)| {
                    egui::pos2(
                        rect.left() + rect.width() * i as f32 / (n - 1) as f32,
                        rect.bottom() - (*ms / peak) as f32 * rect.height(),
                    )
                })
                .collect();
            painter.add(egui::Shape::line(
                pts,
                egui::Stroke::new(1.0, Color32::from_rgb(120, 200, 255)),
            ));
            painter.text(
                rect.left_top(),
                egui::Align2::LEFT_TOP,
                format!("{peak:.0} ms"),
                egui::FontId::monospace(10.0),
                Color32::GRAY,
            );
        });
}
