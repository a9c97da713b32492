use surfcache_world::bsp::Bsp;
use surfcache_world::files::SearchPath;
use surfcache_world::glam::Vec3;
use surfcache_world::{Solid, TourOptions, entities, tour};
fn main() {
    let name = std::env::args().nth(1).unwrap();
    let mut s = SearchPath::empty(Default::default());
    s.add_archive(std::path::Path::new(
        "/usr/share/games/openarena/baseoa/pak1-maps.pk3",
    ))
    .unwrap();
    let bsp = Bsp::parse(&s.read(&format!("maps/{name}.bsp")).unwrap()).unwrap();
    let spawns = entities::spawn_points(&entities::parse_entities(&bsp.entities));
    let solid = Solid::from_bsp(&bsp);
    println!(
        "brushes {} of {}, bounds {:?}",
        solid.brush_count(),
        bsp.brushes.len(),
        solid.bounds()
    );
    for (i, sp) in spawns.iter().enumerate() {
        let o = Vec3::from(sp.origin);
        let col = solid.column(o.x, o.y);
        println!(
            "spawn {i} {o} in_map {} clear {} column {:?}",
            solid.in_map(o),
            solid.point_clear(o, 6.0),
            col.iter()
                .map(|s| (s.bottom, s.top, s.contents))
                .collect::<Vec<_>>()
        );
    }
    if let Some(a) = std::env::args().nth(2) {
        let v: Vec<f32> = a.split(",").map(|x| x.parse().unwrap()).collect();
        dump_column(&bsp, v[0], v[1]);
    }
    let t = tour::plan(&solid, &spawns, &TourOptions::default());
    match t {
        Ok(t) => println!(
            "visits {:?} left {:?} route {}",
            t.visits,
            t.left_out,
            t.route.len()
        ),
        Err(e) => println!("{e}"),
    }
}
#[allow(dead_code)]
fn dump_column(bsp: &Bsp, x: f32, y: f32) {
    for (bi, b) in bsp.brushes.iter().enumerate() {
        let sides = &bsp.brush_sides[b.first_side as usize..(b.first_side + b.num_sides) as usize];
        let (mut lo, mut hi) = (f32::NEG_INFINITY, f32::INFINITY);
        let mut ok = true;
        for s in sides {
            let p = bsp.planes[s.plane as usize];
            let rest = p.dist - p.normal.x * x - p.normal.y * y;
            if p.normal.z.abs() < 1e-6 {
                if rest <= 0.0 {
                    ok = false;
                }
            } else if p.normal.z > 0.0 {
                hi = hi.min(rest / p.normal.z)
            } else {
                lo = lo.max(rest / p.normal.z)
            }
        }
        if ok && lo < hi {
            println!(
                "  brush {bi} z {lo}..{hi} shader {} flags {:#x}",
                bsp.shaders[b.shader as usize].name, bsp.shaders[b.shader as usize].content_flags
            );
        }
    }
    for (si, s) in bsp.surfaces.iter().enumerate() {
        let vs = bsp.surface_vertices(s);
        let (mut lo, mut hi) = (Vec3::splat(1e9), Vec3::splat(-1e9));
        for v in vs {
            lo = lo.min(v.position);
            hi = hi.max(v.position);
        }
        if lo.x <= x && x <= hi.x && lo.y <= y && y <= hi.y {
            println!(
                "  surface {si} {:?} z {}..{} {}",
                s.surface_type, lo.z, hi.z, bsp.shaders[s.shader as usize].name
            );
        }
    }
}
