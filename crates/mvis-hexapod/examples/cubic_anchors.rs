//! Prints the anchors of a cubic hexapod as URDF fixed-joint origins, for writing URDF models.
//!
//! `cargo run --release -p mvis-hexapod --example cubic_anchors -- EDGE CENTRE_Z BASE_Z TOP_Z`

use mvis_hexapod::CubicGeometry;

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let [edge, centre, zb, zt] = args[..] else {
        eprintln!("usage: cubic_anchors EDGE_M CENTRE_Z_M BASE_Z_M TOP_Z_M");
        std::process::exit(2);
    };
    let g = CubicGeometry {
        cube_edge_m: edge,
        cube_center_height_m: centre,
        base_plane_z_m: zb,
        top_plane_z_m: zt,
    };
    match g.build() {
        Ok(h) => {
            for (i, (b, p)) in h
                .base_anchors_m
                .iter()
                .zip(&h.payload_anchors_m)
                .enumerate()
            {
                println!(
                    "strut {i}: base xyz=\"{:.6} {:.6} {:.6}\" payload xyz=\"{:.6} {:.6} {:.6}\" length {:.6} m",
                    b.x,
                    b.y,
                    b.z,
                    p.x,
                    p.y,
                    p.z,
                    (p - b).norm()
                );
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
