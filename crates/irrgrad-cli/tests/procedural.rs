//! The procedural terrain: size, orientation, and a PLY round trip through our own loader.
use irrgrad_cli::procedural::{terrain, write_ply};

#[test]
fn terrain_writes_a_ply_that_loads_back() {
    let mesh = terrain(20_000);
    assert!(mesh.indices.len() >= 20_000 && mesh.indices.len() < 21_000, "{}", mesh.indices.len());
    // Winding faces up (+y) for every triangle of a heightfield.
    let up = mesh.indices.iter().all(|t| {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        (b - a).cross(c - a).y > 0.0
    });
    assert!(up, "terrain triangles must face +y");
    assert!(mesh.positions.iter().all(|p| p.y.abs() <= 0.3 && p.x.abs() <= 1.0));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.ply");
    write_ply(&mesh, &path).unwrap();
    let back = irrgrad::scene::ply::load(&path).unwrap();
    assert_eq!(back.indices, mesh.indices);
    assert_eq!(back.positions, mesh.positions);
}
