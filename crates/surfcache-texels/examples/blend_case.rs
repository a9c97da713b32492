//! Blends one case of the benchmark workload many times, for instruction
//! counts under `valgrind --tool=callgrind` (steady on a busy machine, where
//! wall time is not): `blend_case WIDTH HEIGHT MIP REPEATS [KERNEL|best]
//! [LIGHT_RATIO]`, then divide the instructions of `blend_with_kernel` by
//! `REPEATS × W × H`. The light ratio is 4 unless given (8 and 16: one
//! sample every 8 or 16 texels).

use surfcache_texels::measure::{workload_light_at, workload_texture};
use surfcache_texels::{BlendRequest, Kernel, Rgb565, blend_with_kernel};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, default: u32| args.get(i).map_or(Ok(default), |s| s.parse());
    let (w, h, mip, repeats) = (num(0, 256)?, num(1, 256)?, num(2, 0)?, num(3, 100)?);
    let kernel = match args.get(4).map(String::as_str) {
        None | Some("best") => Kernel::best(),
        Some(name) => Kernel::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or(format!("no kernel {name}"))?,
    };
    let texture = workload_texture();
    let ratio = num(5, 4)?;
    let light = workload_light_at(w << mip, h << mip, ratio);
    let request = BlendRequest::whole(&texture, &light, mip, 37, 11, w, h);
    let mut dst = vec![Rgb565(0); (h as usize - 1) * 256 + w as usize];
    let mut sum = 0u64;
    for _ in 0..repeats {
        blend_with_kernel(kernel, &request, &mut dst, 256)?;
        sum += u64::from(dst[dst.len() / 2].0);
    }
    println!("{w}x{h} mip {mip}, light ratio {ratio}, {kernel}, {repeats} blends (checksum {sum})");
    Ok(())
}
