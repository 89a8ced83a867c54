//! The obstacles of a 2-D scene and their perimeters: the terms of the Bug family's own
//! bounds (Bug1 `d + 1.5·Σpᵢ`, Bug2 `d + ½·Σnᵢpᵢ`).
//!
//! - An obstacle is a connected set of blocked cubes, two cubes connected when they share
//!   an edge or a face: a robot making face moves cannot pass between two cubes that touch
//!   at a corner, so it follows them as one. In walled mode the walls are one obstacle,
//!   with every obstacle that touches them.
//! - Its perimeter pᵢ is the number of face moves a wall follower (left hand on the wall)
//!   makes going once round each of its boundaries, summed over them. A boundary the robot
//!   cannot reach from the start counts too: the bounds only get looser.
//! - nᵢ, the crossings of the line `l` with obstacle i, counts the line's entries into it
//!   and exits from it: twice its runs of blocked cubes (start and goal are free).
//!
//! Only in 2-D, where these bounds are stated; `None` elsewhere.

use crate::bitset::BitSet;
use crate::line::line_cubes;
use crate::scene::Scene;

/// What a scene's obstacles add to the bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Obstacles {
    /// Connected components of blocked cubes.
    pub count: u64,
    /// Σpᵢ over every obstacle.
    pub perimeters: u64,
    /// Σnᵢpᵢ: each obstacle's perimeter times the line's crossings of it.
    pub line_perimeters: u64,
}

/// No component yet.
const UNLABELLED: u32 = u32::MAX;

/// The scene's obstacles, their perimeters and the line's crossings (`None` unless 2-D).
pub fn obstacles(scene: &Scene) -> Option<Obstacles> {
    if scene.dim() != 2 {
        return None;
    }
    let (labels, count) = components(scene);
    let mut perimeter = vec![0u64; count as usize];
    let frame = scene.frame();
    let mut seen = BitSet::new(4 * frame.len());
    for cube in 0..frame.len() {
        if scene.is_blocked(cube) {
            continue;
        }
        for wall in 0..4 {
            let Some(blocked) = neighbour(scene, cube, wall).filter(|&n| scene.is_blocked(n))
            else {
                continue;
            };
            if !seen.get(4 * cube + wall) {
                perimeter[labels[blocked] as usize] += go_round(scene, cube, wall, &mut seen);
            }
        }
    }
    let mut runs = vec![0u64; count as usize];
    let (line, _) = line_cubes(frame, scene.start(), scene.goal());
    for pair in line.windows(2) {
        if !scene.is_blocked(pair[0]) && scene.is_blocked(pair[1]) {
            runs[labels[pair[1]] as usize] += 1;
        }
    }
    Some(Obstacles {
        count: u64::from(count),
        perimeters: perimeter.iter().sum(),
        line_perimeters: (runs.iter().zip(&perimeter))
            .map(|(runs, p)| 2 * runs * p)
            .sum(),
    })
}

/// A component label for every blocked cube of the frame, and how many there are.
fn components(scene: &Scene) -> (Vec<u32>, u32) {
    let frame = scene.frame();
    let mut labels = vec![UNLABELLED; frame.len()];
    let mut count = 0u32;
    let mut stack = Vec::new();
    for cube in 0..frame.len() {
        if !scene.is_blocked(cube) || labels[cube] != UNLABELLED {
            continue;
        }
        labels[cube] = count;
        stack.push(cube);
        while let Some(at) = stack.pop() {
            for offset in frame.around() {
                if let Some(next) = frame.offset(at, offset) {
                    if scene.is_blocked(next) && labels[next] == UNLABELLED {
                        labels[next] = count;
                        stack.push(next);
                    }
                }
            }
        }
        count += 1;
    }
    (labels, count)
}

/// The face neighbour of `cube` in direction `heading` (0 +x, 1 +y, 2 −x, 3 −y: each the
/// one before turned left), or `None` outside the frame.
fn neighbour(scene: &Scene, cube: usize, heading: usize) -> Option<usize> {
    scene.frame().step(cube, heading % 2, heading < 2)
}

/// The free face neighbour of `cube` in direction `heading`, if it is free.
fn free(scene: &Scene, cube: usize, heading: usize) -> Option<usize> {
    neighbour(scene, cube, heading).filter(|&n| !scene.is_blocked(n))
}

fn left(heading: usize) -> usize {
    (heading + 1) % 4
}

fn right(heading: usize) -> usize {
    (heading + 3) % 4
}

/// Follows the boundary from the free `cube`, whose neighbour towards `wall` is blocked,
/// with the left hand on the wall until it stands there again facing as it started;
/// marks every (cube, wall direction) contact it passes and returns its face moves.
///
/// A state is a free cube and a heading with a blocked cube on the left. Ahead blocked:
/// turn right (the cube ahead is the new wall). Ahead free: step; if the cube on the left
/// is then free too, the wall has ended at a corner: turn left and step round it. Every
/// cube visited stays within one cube of a box cube, so inside the frame.
fn go_round(scene: &Scene, cube: usize, wall: usize, seen: &mut BitSet) -> u64 {
    let start = (cube, right(wall));
    let (mut at, mut heading) = start;
    let mut moves = 0;
    // Each contact is passed once a round, and a round turns at most four times in place.
    let most = 4 * seen.len();
    for _ in 0..most {
        seen.set(4 * at + left(heading), true);
        match free(scene, at, heading) {
            None => heading = right(heading),
            Some(ahead) => {
                moves += 1;
                match free(scene, ahead, left(heading)) {
                    None => at = ahead,
                    Some(round) => {
                        moves += 1;
                        heading = left(heading);
                        at = round;
                    }
                }
            }
        }
        if (at, heading) == start {
            return moves;
        }
    }
    debug_assert!(false, "a wall-following round did not close");
    moves
}

#[cfg(test)]
mod tests {
    use super::*;
    use tactbench_schemas::Boundary;

    /// A scene from rows of text (`#` blocked), top row last-y first, start and goal at the
    /// given box points.
    fn scene(rows: &[&str], boundary: Boundary, start: [u32; 2], goal: [u32; 2]) -> Scene {
        let (w, h) = (rows[0].len() as u32, rows.len() as u32);
        let mut scene = Scene::empty(&[w, h], boundary, &start, &goal).unwrap();
        for (r, row) in rows.iter().enumerate() {
            for (x, c) in row.chars().enumerate() {
                if c == '#' {
                    let y = h - 1 - r as u32;
                    let index = scene.frame().index_of_box_point(&[x as u32, y]);
                    scene.set_blocked(index, true);
                }
            }
        }
        scene
    }

    fn of(rows: &[&str], start: [u32; 2], goal: [u32; 2]) -> Obstacles {
        obstacles(&scene(rows, Boundary::Open, start, goal)).unwrap()
    }

    #[test]
    fn a_single_cube_is_eight_moves_round_and_a_bar_ten() {
        // The ring of 8 cubes round one cube; round a 2×1 bar, 10.
        let one = of(&["...", ".#.", "..."], [0, 0], [2, 2]);
        assert_eq!((one.count, one.perimeters), (1, 8));
        let bar = of(&["....", ".##.", "...."], [0, 0], [3, 0]);
        assert_eq!((bar.count, bar.perimeters, bar.line_perimeters), (1, 10, 0));
    }

    #[test]
    fn cubes_touching_at_a_corner_are_one_obstacle() {
        // Two cubes on a diagonal: one obstacle, its round 12 moves (the ring of 12 free
        // cubes about them, each entered once).
        let pair = of(&["....", ".#..", "..#.", "...."], [0, 0], [3, 3]);
        assert_eq!((pair.count, pair.perimeters), (1, 12));
        let apart = of(
            &[".....", ".#...", ".....", "...#.", "....."],
            [0, 0],
            [4, 4],
        );
        assert_eq!((apart.count, apart.perimeters), (2, 16));
    }

    #[test]
    fn a_dead_end_is_walked_in_and_out() {
        // A cup open to the top, its slot one cube wide:
        //   .....
        //   .#.#.
        //   .###.
        //   .....
        // Round the 3×2 block's hull, 2·(3 + 2) + 4 = 14 moves; the slot at (2,2) adds the
        // step into it and the step out: 16.
        let cup = of(&[".....", ".#.#.", ".###.", "....."], [0, 0], [4, 0]);
        assert_eq!((cup.count, cup.perimeters), (1, 14 + 2));
    }

    #[test]
    fn the_line_counts_each_passage_through_an_obstacle_twice() {
        // The line from (0,1) to (4,1) passes through the bar (2,1): n = 2, p = 8.
        let wall = of(&[".....", "..#..", "....."], [0, 1], [4, 1]);
        assert_eq!((wall.perimeters, wall.line_perimeters), (8, 16));
    }

    #[test]
    fn in_walled_mode_the_walls_are_an_obstacle() {
        // An empty 3×2 room: every free cube touches the walls, and the round walks the
        // ring of the six, 2·(3 − 1) + 2·(2 − 1) = 6 moves, turning in place at corners.
        let room = obstacles(&scene(&["...", "..."], Boundary::Walled, [0, 0], [2, 1])).unwrap();
        assert_eq!((room.count, room.perimeters), (1, 6));
    }

    /// `scene` mirrored left to right (`mirror`) or turned a quarter (else), as text rows.
    fn transformed(rows: &[String], mirror: bool) -> Vec<String> {
        let (w, h) = (rows[0].len(), rows.len());
        let at = |x: usize, y: usize| rows[y].as_bytes()[x] as char;
        if mirror {
            rows.iter().map(|r| r.chars().rev().collect()).collect()
        } else {
            (0..w)
                .map(|x| (0..h).rev().map(|y| at(x, y)).collect())
                .collect()
        }
    }

    /// On random scenes, both boundaries: the round closes (no debug assertion), and a
    /// mirrored scene (where the left hand walks as the right hand does here) or one
    /// turned a quarter has the same obstacles and perimeters.
    #[test]
    fn perimeters_do_not_depend_on_the_hand_or_the_turn_of_the_scene() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for case in 0..400 {
            let (w, h) = (3 + (next() % 12) as usize, 3 + (next() % 12) as usize);
            let density = [10, 30, 50][case % 3];
            let rows: Vec<String> = (0..h)
                .map(|_| {
                    (0..w)
                        .map(|_| if next() % 100 < density { '#' } else { '.' })
                        .collect()
                })
                .collect();
            let boundary = if case % 2 == 0 {
                Boundary::Open
            } else {
                Boundary::Walled
            };
            let of = |rows: &[String]| {
                let text: Vec<&str> = rows.iter().map(String::as_str).collect();
                let (w, h) = (rows[0].len() as u32, rows.len() as u32);
                let o = obstacles(&scene(&text, boundary, [0, 0], [w - 1, h - 1])).unwrap();
                (o.count, o.perimeters)
            };
            let here = of(&rows);
            assert_eq!(
                here,
                of(&transformed(&rows, true)),
                "mirrored, case {case}: {rows:?}"
            );
            assert_eq!(
                here,
                of(&transformed(&rows, false)),
                "turned, case {case}: {rows:?}"
            );
        }
    }

    #[test]
    fn not_in_other_dimensions() {
        let cube = Scene::empty(&[3, 3, 3], Boundary::Open, &[0, 0, 0], &[2, 2, 2]).unwrap();
        assert_eq!(obstacles(&cube), None);
    }
}
