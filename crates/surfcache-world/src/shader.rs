//! Shader scripts (`scripts/*.shader`): just enough to find a surface's
//! texture.
//!
//! A script is a list of `name { … }` blocks; inside, global keywords and
//! stages `{ … }`. We read:
//!
//! - `surfaceparm sky`, `surfaceparm nodraw`, `surfaceparm nolightmap` and
//!   `skyparms`: the surface carries no cached surface;
//! - `cull none` / `cull disable` / `cull twosided`: the surface is seen from
//!   both sides;
//! - the first stage whose `map` (or `clampmap`, or the first frame of
//!   `animMap`) is neither `$lightmap` nor `$whiteimage`: its image is the
//!   diffuse texture, and that stage's `tcMod scale` multiplies the texture
//!   coordinates.
//!
//! Everything else (blend functions, waves, deforms) is beyond what a surface
//! cache of diffuse × light needs and is ignored. When a shader name has no
//! script, the name itself is the image, as in the game.

use std::collections::HashMap;

/// What the crate needs of one shader.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ShaderInfo {
    /// The diffuse image path as written (its extension is not trusted), or
    /// `None` when no stage names one.
    pub image: Option<String>,
    /// `tcMod scale` of the diffuse stage (1, 1 when absent).
    pub tc_scale: [f32; 2],
    /// `surfaceparm sky` or `skyparms`.
    pub sky: bool,
    /// `surfaceparm nodraw`.
    pub nodraw: bool,
    /// `surfaceparm nolightmap`.
    pub nolightmap: bool,
    /// `cull none`, `disable` or `twosided`.
    pub two_sided: bool,
}

/// All shaders of a set of scripts, by lower-case name.
#[derive(Clone, Debug, Default)]
pub struct ShaderTable {
    shaders: HashMap<String, ShaderInfo>,
}

impl ShaderTable {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Parses one script and adds its shaders; a name already known keeps
    /// its first definition.
    pub fn add_script(&mut self, text: &str) {
        let mut t = Tokenizer::new(text);
        while let Some(name) = t.next() {
            if name == "{" || name == "}" {
                continue;
            }
            if t.peek().as_deref() != Some("{") {
                continue;
            }
            t.next();
            let info = parse_body(&mut t);
            self.shaders
                .entry(name.to_ascii_lowercase())
                .or_insert(info);
        }
    }

    /// The shader called `name`, if a script defines it.
    pub fn get(&self, name: &str) -> Option<&ShaderInfo> {
        self.shaders.get(&name.to_ascii_lowercase())
    }

    /// Number of shaders defined.
    pub fn len(&self) -> usize {
        self.shaders.len()
    }

    /// Whether no shader is defined.
    pub fn is_empty(&self) -> bool {
        self.shaders.is_empty()
    }
}

fn parse_body(t: &mut Tokenizer) -> ShaderInfo {
    let mut info = ShaderInfo {
        tc_scale: [1.0, 1.0],
        ..ShaderInfo::default()
    };
    let mut found_stage = false;
    while let Some(tok) = t.next() {
        match tok.to_ascii_lowercase().as_str() {
            "}" => break,
            "{" => {
                let (image, scale) = parse_stage(t);
                if !found_stage && let Some(img) = image {
                    found_stage = true;
                    info.image = Some(img);
                    info.tc_scale = scale;
                }
            }
            "surfaceparm" => match t.rest_of_line().first().map(|s| s.to_ascii_lowercase()) {
                Some(p) if p == "sky" => info.sky = true,
                Some(p) if p == "nodraw" => info.nodraw = true,
                Some(p) if p == "nolightmap" => info.nolightmap = true,
                _ => {}
            },
            "skyparms" => {
                info.sky = true;
                t.rest_of_line();
            }
            "cull" => {
                if let Some(v) = t.rest_of_line().first() {
                    let v = v.to_ascii_lowercase();
                    info.two_sided = v == "none" || v == "disable" || v == "twosided";
                }
            }
            _ => {
                t.rest_of_line();
            }
        }
    }
    info
}

/// Reads a stage up to its `}`: (diffuse image, tcMod scale).
fn parse_stage(t: &mut Tokenizer) -> (Option<String>, [f32; 2]) {
    let mut image = None;
    let mut scale = [1.0f32, 1.0];
    let mut depth = 0;
    while let Some(tok) = t.next() {
        match tok.to_ascii_lowercase().as_str() {
            "{" => depth += 1,
            "}" => {
                if depth == 0 {
                    break;
                }
                depth -= 1;
            }
            "map" | "clampmap" => {
                let args = t.rest_of_line();
                if let Some(a) = args.first() {
                    let low = a.to_ascii_lowercase();
                    if !low.starts_with('$') {
                        image = Some(a.clone());
                    }
                }
            }
            "animmap" => {
                let args = t.rest_of_line();
                if let Some(a) = args.get(1) {
                    image = Some(a.clone());
                }
            }
            "tcmod" => {
                let args = t.rest_of_line();
                if args
                    .first()
                    .is_some_and(|a| a.eq_ignore_ascii_case("scale"))
                {
                    let p = |i: usize| args.get(i).and_then(|a| a.parse::<f32>().ok());
                    if let (Some(s), Some(u)) = (p(1), p(2))
                        && s.is_finite()
                        && u.is_finite()
                        && s != 0.0
                        && u != 0.0
                    {
                        scale = [scale[0] * s, scale[1] * u];
                    }
                }
            }
            _ => {
                t.rest_of_line();
            }
        }
    }
    (image, scale)
}

/// Quake 3's script tokenizer: whitespace-separated words, `"quoted
/// strings"`, `//` and `/* */` comments; braces are words of their own.
struct Tokenizer<'a> {
    s: &'a [u8],
    pos: usize,
    peeked: Option<(String, bool)>,
}

impl<'a> Tokenizer<'a> {
    fn new(text: &'a str) -> Self {
        Tokenizer {
            s: text.as_bytes(),
            pos: 0,
            peeked: None,
        }
    }

    /// The next token and whether a line break came before it.
    fn raw_next(&mut self) -> Option<(String, bool)> {
        if let Some(p) = self.peeked.take() {
            return Some(p);
        }
        let s = self.s;
        let mut newline = false;
        loop {
            while self.pos < s.len() && s[self.pos].is_ascii_whitespace() {
                newline |= s[self.pos] == b'\n';
                self.pos += 1;
            }
            if self.pos + 1 < s.len() && s[self.pos] == b'/' && s[self.pos + 1] == b'/' {
                while self.pos < s.len() && s[self.pos] != b'\n' {
                    self.pos += 1;
                }
                continue;
            }
            if self.pos + 1 < s.len() && s[self.pos] == b'/' && s[self.pos + 1] == b'*' {
                self.pos += 2;
                while self.pos + 1 < s.len() && !(s[self.pos] == b'*' && s[self.pos + 1] == b'/') {
                    newline |= s[self.pos] == b'\n';
                    self.pos += 1;
                }
                self.pos = (self.pos + 2).min(s.len());
                continue;
            }
            break;
        }
        if self.pos >= s.len() {
            return None;
        }
        let start = self.pos;
        let tok = match s[start] {
            b'{' | b'}' => {
                self.pos += 1;
                &s[start..start + 1]
            }
            b'"' => {
                let end = s[start + 1..]
                    .iter()
                    .position(|&c| c == b'"' || c == b'\n')
                    .map_or(s.len(), |p| start + 1 + p);
                self.pos = (end + 1).min(s.len());
                &s[start + 1..end]
            }
            _ => {
                while self.pos < s.len()
                    && !s[self.pos].is_ascii_whitespace()
                    && s[self.pos] != b'{'
                    && s[self.pos] != b'}'
                {
                    self.pos += 1;
                }
                &s[start..self.pos]
            }
        };
        Some((String::from_utf8_lossy(tok).into_owned(), newline))
    }

    fn next(&mut self) -> Option<String> {
        self.raw_next().map(|(t, _)| t)
    }

    fn peek(&mut self) -> Option<String> {
        if self.peeked.is_none() {
            self.peeked = self.raw_next();
        }
        self.peeked.as_ref().map(|(t, _)| t.clone())
    }

    /// The remaining tokens of the current line (braces excluded).
    fn rest_of_line(&mut self) -> Vec<String> {
        let mut out = Vec::new();
        loop {
            match self.raw_next() {
                Some((t, false)) if t != "{" && t != "}" => out.push(t),
                Some(other) => {
                    self.peeked = Some(other);
                    break;
                }
                None => break,
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diffuse_stage_scale_and_flags() {
        let mut t = ShaderTable::new();
        t.add_script(
            r#"
// comment
textures/base/floor
{
    qer_editorimage textures/base/floor_ed.tga
    {
        map $lightmap
        rgbGen identity
    }
    {
        map textures/base/floor.tga
        blendFunc filter
        tcMod scale 2 0.5
    }
}
textures/skies/blue { surfaceparm sky surfaceparm noimpact skyparms - 512 - }
textures/fence
{
    cull none
    /* block
       comment */
    { animMap 5 textures/a.tga textures/b.tga }
}
"#,
        );
        assert_eq!(t.len(), 3);
        let f = t.get("Textures/Base/Floor").unwrap();
        assert_eq!(f.image.as_deref(), Some("textures/base/floor.tga"));
        assert_eq!(f.tc_scale, [2.0, 0.5]);
        assert!(t.get("textures/skies/blue").unwrap().sky);
        let fence = t.get("textures/fence").unwrap();
        assert!(fence.two_sided);
        assert_eq!(fence.image.as_deref(), Some("textures/a.tga"));
    }

    #[test]
    fn garbage_does_not_panic() {
        let mut t = ShaderTable::new();
        t.add_script("{ { } } name { map \"unterminated");
        t.add_script("/* never closed");
        t.add_script("a { { tcMod scale x } ");
    }
}
