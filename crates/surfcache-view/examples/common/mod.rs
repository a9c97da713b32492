//! What the examples share.

/// A size argument, `WxH` (without one, 640×480).
pub fn size_arg(arg: Option<String>) -> Result<(u32, u32), Box<dyn std::error::Error>> {
    match arg {
        Some(s) => {
            let (w, h) = s.split_once('x').ok_or("size as WxH")?;
            Ok((w.parse()?, h.parse()?))
        }
        None => Ok((640, 480)),
    }
}
