//! Writes the built-in robot's mesh twin: the same URDF with every box as an STL mesh (in
//! millimetres, the URDF's scale 0.001, under `package://body_description/meshes/`), and the
//! same roles file, into `OUT`. It is the same body through the mesh path (the loader, the scale,
//! the package lookup, convex hulls for contacts, triangle ray casts for the cameras), for
//! BENCHMARKS.md's `bench sim` of a mesh body beside the primitive one:
//!
//! `cargo run --release -p within-reach-experiments --example mesh_body -- OUT`, then
//! `within-reach bench sim --robot OUT` and `within-reach bench sim`.
//!
//! Run time: under a second.
use std::path::PathBuf;
use within_reach_experiments::Args;

fn main() {
    let args = Args::parse("usage: mesh_body OUT", &[]);
    let out: PathBuf = args.positional_or(0, "OUT", PathBuf::from("mesh-body"));
    args.finish();
    let (urdf, n) =
        within_reach_sim::mesh::write_boxes_as_meshes(within_reach_sim::assets::URDF, &out, "body_description")
            .unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    std::fs::write(out.join("robot.urdf"), urdf).expect("write the URDF");
    std::fs::write(out.join("roles.toml"), within_reach_sim::assets::ROLES).expect("write the roles");
    println!("wrote {} ({n} boxes as STL meshes)", out.display());
}
