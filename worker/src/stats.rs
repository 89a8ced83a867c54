//! Scene statistics: reachability, shortest path, boundary-cube counts (`S`), and in 2-D
//! the obstacles and their perimeters ([`crate::obstacles`]).
//!
//! A boundary cube (paper, section 5) is a free cube that shares an edge or a face with a
//! blocked cube: some blocked cube differs from it by ±1 in one or two coordinates. In
//! open mode the free cubes just outside the box count; in walled mode the room's walls
//! are blocked cubes like any other.
//!
//! Both sets are computed by dilation of the blocked bitset: the face neighbours of the
//! blocked cubes are the union of its 2n axis shifts `F_a = B ∪ (B ± stride_a)`, and the
//! edge neighbours add the shifts of each `F_a` along every other axis. No shift wraps
//! into a free cube: in open mode every blocked cube lies inside the box, so its shifts
//! stay in the frame; in walled mode a shift that wraps past the end of a row lands on the
//! frame's outer layer, which is blocked. [`reference`](mod@reference) keeps the cube-by-cube count.

use crate::bitset::BitSet;
use crate::obstacles::obstacles;
use crate::scene::Scene;
use crate::search::start_component;
use tactbench_schemas::record::SceneStats;

/// Boundary cubes of a scene, by both definitions.
pub struct Surface {
    /// Free cubes sharing an edge or a face with a blocked cube.
    pub edge_or_face: BitSet,
    /// Free cubes sharing a face with a blocked cube.
    pub face: BitSet,
}

/// Marks every boundary cube of the scene.
pub fn boundary_cubes(scene: &Scene) -> Surface {
    let frame = scene.frame();
    let blocked = scene.blocked();
    let mut face = blocked.clone();
    let mut edge_or_face = blocked.clone();
    for axis in 0..frame.dim() {
        let stride = frame.stride(axis) as isize;
        let mut along = blocked.clone();
        along.or_shifted(blocked, stride);
        along.or_shifted(blocked, -stride);
        for (f, a) in face.words_mut().iter_mut().zip(along.words()) {
            *f |= a;
        }
        for other in axis + 1..frame.dim() {
            let other_stride = frame.stride(other) as isize;
            edge_or_face.or_shifted(&along, other_stride);
            edge_or_face.or_shifted(&along, -other_stride);
        }
    }
    for (e, f) in edge_or_face.words_mut().iter_mut().zip(face.words()) {
        *e |= f;
    }
    for set in [&mut face, &mut edge_or_face] {
        for (word, b) in set.words_mut().iter_mut().zip(blocked.words()) {
            *word &= !b;
        }
    }
    Surface { edge_or_face, face }
}

/// Everything the scenes table records about a scene's geometry.
pub fn scene_stats(scene: &Scene) -> SceneStats {
    scene_stats_and_surface(scene).0
}

/// [`scene_stats`], and the boundary cubes it counted (the harness counts probe moves
/// with them).
pub fn scene_stats_and_surface(scene: &Scene) -> (SceneStats, Surface) {
    let component = start_component(scene);
    let surface = boundary_cubes(scene);
    let obstacles = obstacles(scene);
    let stats = SceneStats {
        manhattan: scene.manhattan(),
        shortest: component.shortest,
        reachable: component.shortest.is_some(),
        blocked_cubes: scene.blocked_cubes(),
        surface: surface.edge_or_face.count_ones(),
        surface_face: surface.face.count_ones(),
        surface_start: surface.edge_or_face.count_and(&component.reached),
        surface_faces: exposed_faces(scene),
        obstacles: obstacles.map(|o| o.count),
        perimeters: obstacles.map(|o| o.perimeters),
        line_perimeters: obstacles.map(|o| o.line_perimeters),
    };
    (stats, surface)
}

/// The obstacles' area as the paper's section 2 reads S ("roughly the area of all of the
/// C-space obstacles"): the faces between a blocked cube and a free cube the robot may
/// stand in (walls count in walled mode; in open mode the free layer around the box is
/// such a cube). Fixture 1 of docs/findings.md has 59 boundary cubes but 116 such faces.
///
/// Counted from the blocked side: for each of the 2n face directions, the blocked cubes
/// shifted one step that land on a free cube. A shift never wraps onto a free cube (see
/// the module doc), and one that leaves the frame leaves it. [`reference::exposed_faces`]
/// keeps the cube-by-cube count.
pub fn exposed_faces(scene: &Scene) -> u64 {
    let frame = scene.frame();
    let blocked = scene.blocked();
    let mut moved = BitSet::new(blocked.len());
    let mut faces = 0;
    for axis in 0..frame.dim() {
        let stride = frame.stride(axis) as isize;
        for shift in [stride, -stride] {
            moved.words_mut().fill(0);
            moved.or_shifted(blocked, shift);
            faces += moved
                .words()
                .iter()
                .zip(blocked.words())
                .map(|(m, b)| u64::from((m & !b).count_ones()))
                .sum::<u64>();
        }
    }
    faces
}

/// The first, cube-by-cube statistics, kept as the reference for tests and benchmarks.
pub mod reference {
    use super::Surface;
    use crate::bitset::BitSet;
    use crate::scene::Scene;
    use crate::search::reference::{breadth_first, BfsTree};
    use std::convert::Infallible;
    use tactbench_schemas::record::SceneStats;

    /// Marks every boundary cube of the scene.
    pub fn boundary_cubes(scene: &Scene) -> Surface {
        let frame = scene.frame();
        let mut edge_or_face = BitSet::new(frame.len());
        let mut face = BitSet::new(frame.len());
        let near: Vec<_> = frame.around().iter().filter(|o| o.nonzero <= 2).collect();
        for cube in frame.box_indices() {
            if !scene.is_blocked(cube) {
                continue;
            }
            // Box cubes are never on the frame's rim, so every offset stays inside it.
            for offset in &near {
                let neighbour = cube.wrapping_add_signed(offset.step);
                if !scene.is_blocked(neighbour) {
                    edge_or_face.set(neighbour, true);
                    if offset.nonzero == 1 {
                        face.set(neighbour, true);
                    }
                }
            }
        }
        if scene.outside_is_blocked() {
            mark_cubes_against_walls(scene, &mut edge_or_face, &mut face);
        }
        Surface { edge_or_face, face }
    }

    /// In a room, a free box cube touches a wall cube by an edge or a face exactly when one of
    /// its coordinates is on the box's extreme layer, and then it touches one by a face.
    fn mark_cubes_against_walls(scene: &Scene, edge_or_face: &mut BitSet, face: &mut BitSet) {
        let frame = scene.frame();
        let mut coords = vec![0i64; frame.dim()];
        for cube in frame.box_indices() {
            if scene.is_blocked(cube) {
                continue;
            }
            frame.write_coords(cube, &mut coords);
            let on_wall = coords
                .iter()
                .zip(frame.sides())
                .any(|(&c, &side)| c == 0 || c == i64::from(side) - 1);
            if on_wall {
                edge_or_face.set(cube, true);
                face.set(cube, true);
            }
        }
    }

    /// The start's component (full BFS, not stopped at the goal).
    pub fn start_component(scene: &Scene) -> BfsTree {
        match breadth_first::<Infallible>(scene, false, || Ok(())) {
            Ok(tree) => tree,
            Err(never) => match never {},
        }
    }

    /// Everything the scenes table records about a scene's geometry.
    pub fn scene_stats(scene: &Scene) -> SceneStats {
        let component = start_component(scene);
        let surface = boundary_cubes(scene);
        let shortest = component
            .path_to(scene.goal())
            .map(|path| path.len() as u64 - 1);
        let surface_start = surface
            .edge_or_face
            .ones()
            .filter(|&cube| component.reached(cube))
            .count() as u64;
        let obstacles = crate::obstacles::obstacles(scene);
        SceneStats {
            manhattan: scene.manhattan(),
            shortest,
            reachable: shortest.is_some(),
            blocked_cubes: scene.blocked_cubes(),
            surface: surface.edge_or_face.count_ones(),
            surface_face: surface.face.count_ones(),
            surface_start,
            surface_faces: exposed_faces(scene),
            // One way of counting them only: nothing here was sped up.
            obstacles: obstacles.map(|o| o.count),
            perimeters: obstacles.map(|o| o.perimeters),
            line_perimeters: obstacles.map(|o| o.line_perimeters),
        }
    }

    /// The exposed faces, free cube by free cube (the first count of
    /// [`super::exposed_faces`]).
    pub fn exposed_faces(scene: &Scene) -> u64 {
        let frame = scene.frame();
        (0..frame.len())
            .filter(|&cube| !scene.is_blocked(cube))
            .map(|cube| {
                scene
                    .face_neighbours(cube)
                    .filter(|&n| scene.is_blocked(n))
                    .count() as u64
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tactbench_schemas::Boundary;

    fn single_blocked_cube(dim: usize) -> Scene {
        let sides = vec![5u32; dim];
        let mut scene = Scene::empty(&sides, Boundary::Open, &vec![0; dim], &vec![4; dim]).unwrap();
        let centre = scene.frame().index_of_box_point(&vec![2; dim]);
        scene.set_blocked(centre, true);
        scene
    }

    #[test]
    fn a_single_blocked_cube_has_2n_squared_boundary_cubes_and_2n_faces() {
        for dim in 1..=6 {
            let stats = scene_stats(&single_blocked_cube(dim));
            let n = dim as u64;
            assert_eq!(stats.surface, 2 * n * n, "dim {dim}");
            assert_eq!(stats.surface_face, 2 * n, "dim {dim}");
            // In 1-D the cube cuts the line in two: the start sees only its own side.
            let start_side = if dim == 1 { 1 } else { 2 * n * n };
            assert_eq!(stats.surface_start, start_side, "dim {dim}");
            assert_eq!(stats.blocked_cubes, 1);
        }
    }

    #[test]
    fn walls_of_a_room_make_its_outer_layer_boundary() {
        let scene = Scene::empty(&[4, 3], Boundary::Walled, &[0, 0], &[3, 2]).unwrap();
        let stats = scene_stats(&scene);
        // every cube of a 4×3 room touches a wall except the 2×1 core
        assert_eq!(stats.surface, 10);
        assert_eq!(stats.surface_face, 10);
        assert_eq!(stats.shortest, Some(5));
    }

    #[test]
    fn open_scenes_can_be_walked_around_outside_the_box() {
        let mut scene = Scene::empty(&[3, 3], Boundary::Open, &[0, 1], &[2, 1]).unwrap();
        for y in 0..3 {
            let cube = scene.frame().index_of_box_point(&[1, y]);
            scene.set_blocked(cube, true);
        }
        assert_eq!(scene_stats(&scene).shortest, Some(6));
        let mut room = Scene::empty(&[3, 3], Boundary::Walled, &[0, 1], &[2, 1]).unwrap();
        for y in 0..3 {
            let cube = room.frame().index_of_box_point(&[1, y]);
            room.set_blocked(cube, true);
        }
        assert_eq!(scene_stats(&room).shortest, None);
    }
}
