//! A borrowed buffer of 32-bit pixels and the few shapes the debugger and a
//! HUD need: filled, blended and outlined rectangles, and lines.
//!
//! Pixels are `0x00RRGGBB`, row major with no padding: the layout that
//! window buffers (softbuffer, minifb) present directly, so a live view
//! draws straight into the window's memory. Every shape is clipped to the
//! buffer; coordinates are signed so that a shape may start off-screen.

/// A colour, `0x00RRGGBB`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Color(pub u32);

impl Color {
    /// From 8-bit channels.
    pub const fn rgb(r: u8, g: u8, b: u8) -> Color {
        Color(((r as u32) << 16) | ((g as u32) << 8) | b as u32)
    }

    /// The 8-bit channels.
    pub const fn channels(self) -> [u8; 3] {
        [(self.0 >> 16) as u8, (self.0 >> 8) as u8, self.0 as u8]
    }

    /// `self` moved towards `other` by `t` in `0..=1` (each channel rounded).
    pub fn mix(self, other: Color, t: f32) -> Color {
        let t = t.clamp(0.0, 1.0);
        let [a0, a1, a2] = self.channels();
        let [b0, b1, b2] = other.channels();
        let m = |a: u8, b: u8| (f32::from(a) + (f32::from(b) - f32::from(a)) * t).round() as u8;
        Color::rgb(m(a0, b0), m(a1, b1), m(a2, b2))
    }
}

/// A rectangle of pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Rect {
    /// Left column.
    pub x: i32,
    /// Top row.
    pub y: i32,
    /// Width in pixels.
    pub w: u32,
    /// Height in pixels.
    pub h: u32,
}

impl Rect {
    /// A rectangle.
    pub const fn new(x: i32, y: i32, w: u32, h: u32) -> Rect {
        Rect { x, y, w, h }
    }

    /// Whether the pixel `(px, py)` is inside.
    pub fn contains(&self, px: i32, py: i32) -> bool {
        px >= self.x
            && py >= self.y
            && i64::from(px) < i64::from(self.x) + i64::from(self.w)
            && i64::from(py) < i64::from(self.y) + i64::from(self.h)
    }
}

/// A buffer of `width × height` pixels to draw into.
pub struct Canvas<'a> {
    width: u32,
    height: u32,
    pixels: &'a mut [u32],
}

impl<'a> Canvas<'a> {
    /// A canvas over `pixels`, which must hold exactly `width × height`
    /// pixels; `None` otherwise.
    pub fn new(pixels: &'a mut [u32], width: u32, height: u32) -> Option<Canvas<'a>> {
        (pixels.len() as u64 == u64::from(width) * u64::from(height)).then_some(Canvas {
            width,
            height,
            pixels,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, row major.
    pub fn pixels(&self) -> &[u32] {
        self.pixels
    }

    /// The pixels, writable.
    pub fn pixels_mut(&mut self) -> &mut [u32] {
        self.pixels
    }

    /// The pixel at `(x, y)`, if inside.
    pub fn get(&self, x: i32, y: i32) -> Option<Color> {
        self.index(x, y).map(|i| Color(self.pixels[i]))
    }

    /// Sets the pixel at `(x, y)` if it is inside.
    pub fn put(&mut self, x: i32, y: i32, c: Color) {
        if let Some(i) = self.index(x, y) {
            self.pixels[i] = c.0;
        }
    }

    fn index(&self, x: i32, y: i32) -> Option<usize> {
        (x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height)
            .then(|| y as usize * self.width as usize + x as usize)
    }

    /// The part of `r` inside the canvas, as column and row ranges.
    fn clip(&self, r: Rect) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let span = |start: i32, len: u32, limit: u32| {
            let a = i64::from(start).clamp(0, i64::from(limit));
            let b = (i64::from(start) + i64::from(len)).clamp(0, i64::from(limit));
            a as usize..b as usize
        };
        (span(r.x, r.w, self.width), span(r.y, r.h, self.height))
    }

    /// Fills the whole canvas.
    pub fn clear(&mut self, c: Color) {
        self.pixels.fill(c.0);
    }

    /// Fills `r`.
    pub fn fill(&mut self, r: Rect, c: Color) {
        let (xs, ys) = self.clip(r);
        let w = self.width as usize;
        for y in ys {
            self.pixels[y * w + xs.start..y * w + xs.end].fill(c.0);
        }
    }

    /// Moves every pixel of `r` towards `c` by `alpha` in `0..=1`: a
    /// translucent panel behind text.
    pub fn blend(&mut self, r: Rect, c: Color, alpha: f32) {
        let (xs, ys) = self.clip(r);
        let w = self.width as usize;
        // Fixed point, 8 bits: exact enough for a panel, and cheap.
        let a = (alpha.clamp(0.0, 1.0) * 256.0) as u32;
        let [cr, cg, cb] = c.channels().map(u32::from);
        for y in ys {
            for p in &mut self.pixels[y * w + xs.start..y * w + xs.end] {
                let (r0, g0, b0) = ((*p >> 16) & 255, (*p >> 8) & 255, *p & 255);
                let m = |s: u32, d: u32| (s * (256 - a) + d * a) >> 8;
                *p = (m(r0, cr) << 16) | (m(g0, cg) << 8) | m(b0, cb);
            }
        }
    }

    /// Draws the one-pixel border of `r`.
    pub fn outline(&mut self, r: Rect, c: Color) {
        if r.w == 0 || r.h == 0 {
            return;
        }
        let right = r.x + r.w as i32 - 1;
        let bottom = r.y + r.h as i32 - 1;
        self.fill(Rect::new(r.x, r.y, r.w, 1), c);
        self.fill(Rect::new(r.x, bottom, r.w, 1), c);
        self.fill(Rect::new(r.x, r.y, 1, r.h), c);
        self.fill(Rect::new(right, r.y, 1, r.h), c);
    }

    /// A line from `(x0, y0)` to `(x1, y1)`, both ends included.
    pub fn line(&mut self, (x0, y0): (i32, i32), (x1, y1): (i32, i32), c: Color) {
        // Bresenham: integer steps along the longer axis.
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
        let (mut x, mut y, mut err) = (x0, y0, dx + dy);
        loop {
            self.put(x, y, c);
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RED: Color = Color::rgb(255, 0, 0);

    #[test]
    fn shapes_are_clipped_to_the_canvas() {
        let mut px = vec![0u32; 4 * 3];
        let mut c = Canvas::new(&mut px, 4, 3).unwrap();
        c.fill(Rect::new(-2, 1, 4, 10), RED);
        let set: Vec<(i32, i32)> = (0..3)
            .flat_map(|y| (0..4).map(move |x| (x, y)))
            .filter(|&(x, y)| c.get(x, y) == Some(RED))
            .collect();
        assert_eq!(set, vec![(0, 1), (1, 1), (0, 2), (1, 2)]);
        c.line((-5, 0), (10, 0), RED);
        assert!((0..4).all(|x| c.get(x, 0) == Some(RED)));
    }

    #[test]
    fn a_canvas_needs_the_right_number_of_pixels() {
        let mut px = vec![0u32; 11];
        assert!(Canvas::new(&mut px, 4, 3).is_none());
    }

    #[test]
    fn outline_leaves_the_inside() {
        let mut px = vec![0u32; 5 * 5];
        let mut c = Canvas::new(&mut px, 5, 5).unwrap();
        c.outline(Rect::new(0, 0, 5, 5), RED);
        assert_eq!(c.get(2, 2), Some(Color(0)));
        assert_eq!(c.get(4, 2), Some(RED));
        assert_eq!(c.get(2, 4), Some(RED));
    }

    #[test]
    fn blend_moves_towards_the_colour() {
        let mut px = vec![Color::rgb(0, 0, 200).0; 1];
        let mut c = Canvas::new(&mut px, 1, 1).unwrap();
        c.blend(Rect::new(0, 0, 1, 1), Color::rgb(200, 0, 0), 0.5);
        assert_eq!(c.get(0, 0), Some(Color::rgb(100, 0, 100)));
        let mixed = Color::rgb(0, 0, 200).mix(Color::rgb(200, 0, 0), 0.25);
        assert_eq!(mixed, Color::rgb(50, 0, 150));
    }
}
