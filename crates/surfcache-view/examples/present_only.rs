//! What the window costs a frame without any rendering: the viewer's
//! present path alone, to set beside the renderer's frame time.
//!
//! ```sh
//! xvfb-run -a cargo run --release -p surfcache-view --example present_only [-- MODE [FRAMES [WxH]]]
//! ```
//!
//! Each frame takes the window's buffer (softbuffer waits there for the X
//! server to finish copying the previous frame out of shared memory),
//! writes the view into it and presents it, as the viewer does. MODE says
//! what is written:
//!
//! - `none`: nothing (the present and the X server's copy alone);
//! - `copy`: a prepared frame of window pixels copied in (what a renderer
//!   that textured straight into 32-bit pixels would leave);
//! - `convert`: an RGB565 frame converted through the table of
//!   [`surfcache_render::xrgb8888`], on this thread (what the viewer did
//!   before the renderer wrote the window's pixels itself);
//! - `arith`: the same conversion by arithmetic (`(c × 527 + 23) >> 6`
//!   for 5 bits, `(c × 259 + 33) >> 6` for 6, checked against the table
//!   for every colour at start), to compare with the table's loads.
//!
//! It prints this process's wall and CPU time a frame; the X server's CPU
//! time is read by the caller (e.g. from `/proc/PID/stat` of Xvfb before
//! and after).

mod common;

use std::num::NonZeroU32;
use std::rc::Rc;
use std::time::{Duration, Instant};

use softbuffer::{Context, Surface};
use surfcache_render::{Frame, xrgb8888};
use surfcache_texels::Rgb565;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Window, WindowId};

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    None,
    Copy,
    Convert,
    Arith,
}

/// `Rgb565::to_rgb8` as a window pixel, in 16-bit arithmetic.
fn xrgb(p: u16) -> u32 {
    let r = ((p >> 11) * 527 + 23) >> 6;
    let g = (((p >> 5) & 63) * 259 + 33) >> 6;
    let b = ((p & 31) * 527 + 23) >> 6;
    (u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b)
}

struct App {
    mode: Mode,
    frames: u32,
    size: (u32, u32),
    window: Option<Rc<Window>>,
    surface: Option<Surface<Rc<Window>, Rc<Window>>>,
    frame: Frame,
    prepared: Vec<u32>,
    done: u32,
    started: Option<(Instant, Duration)>,
    result: Option<(Duration, Duration)>,
}

/// This process's user + system CPU time.
fn cpu_time() -> Duration {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command's closing parenthesis; utime and stime
    // are the 14th and 15th of the line, in clock ticks (100 a second).
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<u64> = rest
        .split_whitespace()
        .map(|v| v.parse().unwrap_or(0))
        .collect();
    let ticks = f.get(11).copied().unwrap_or(0) + f.get(12).copied().unwrap_or(0);
    Duration::from_millis(ticks * 10)
}

/// Frames left out at the start (the window mapping).
const WARM: u32 = 30;

impl App {
    fn frame(&mut self) {
        let (w, h) = self.size;
        let surface = self.surface.as_mut().expect("opened");
        surface
            .resize(NonZeroU32::new(w).unwrap(), NonZeroU32::new(h).unwrap())
            .unwrap();
        let mut buffer = surface.buffer_mut().unwrap();
        match self.mode {
            Mode::None => {}
            Mode::Copy => buffer.copy_from_slice(&self.prepared),
            Mode::Convert => {
                for (d, s) in buffer.iter_mut().zip(&self.frame.pixels) {
                    *d = xrgb8888(*s);
                }
            }
            Mode::Arith => {
                for (d, s) in buffer.iter_mut().zip(&self.frame.pixels) {
                    *d = xrgb(s.0);
                }
            }
        }
        buffer.present().unwrap();
        self.done += 1;
        if self.done == WARM {
            self.started = Some((Instant::now(), cpu_time()));
        }
        if self.done == WARM + self.frames {
            let (t, c) = self.started.expect("started");
            self.result = Some((t.elapsed(), cpu_time() - c));
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        event_loop.set_control_flow(ControlFlow::Poll);
        let attrs = Window::default_attributes()
            .with_title("present only")
            .with_inner_size(PhysicalSize::new(self.size.0, self.size.1));
        let window = Rc::new(event_loop.create_window(attrs).unwrap());
        let context = Context::new(window.clone()).unwrap();
        self.surface = Some(Surface::new(&context, window.clone()).unwrap());
        self.window = Some(window);
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::RedrawRequested if self.result.is_none() => {
                self.frame();
                if self.result.is_some() {
                    event_loop.exit();
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(w) = &self.window {
            w.request_redraw();
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mode = match args.next().as_deref() {
        None | Some("convert") => Mode::Convert,
        Some("copy") => Mode::Copy,
        Some("arith") => Mode::Arith,
        Some("none") => Mode::None,
        Some(m) => return Err(format!("mode `{m}`: none, copy, convert or arith").into()),
    };
    let frames: u32 = args.next().map_or(Ok(2000), |a| a.parse())?;
    let (w, h) = common::size_arg(args.next())?;
    let mut frame = Frame::new(w, h);
    for (i, p) in frame.pixels.iter_mut().enumerate() {
        *p = Rgb565((i as u32).wrapping_mul(2_654_435_761) as u16);
    }
    for v in 0..=u16::MAX {
        assert_eq!(xrgb(v), xrgb8888(Rgb565(v)));
    }
    let prepared = frame.pixels.iter().map(|&p| xrgb8888(p)).collect();
    let mut app = App {
        mode,
        frames,
        size: (w, h),
        window: None,
        surface: None,
        frame,
        prepared,
        done: 0,
        started: None,
        result: None,
    };
    EventLoop::new()?.run_app(&mut app)?;
    let (wall, cpu) = app.result.ok_or("the window closed early")?;
    let n = f64::from(frames);
    println!(
        "{} {frames} presents of {w}x{h}: {:.3} ms a frame wall, {:.3} ms CPU of this process",
        match mode {
            Mode::None => "none",
            Mode::Copy => "copy",
            Mode::Convert => "convert",
            Mode::Arith => "arith",
        },
        wall.as_secs_f64() * 1000.0 / n,
        cpu.as_secs_f64() * 1000.0 / n
    );
    Ok(())
}
