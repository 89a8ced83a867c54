//! The frame: the scene's box grown by one cube on each side, flattened to indices.
//!
//! Box coordinates run over `0..side` on each axis; the frame adds the layer at `-1` and
//! at `side`, so that every cube a path can need (DESIGN §2) has an index and no planner
//! indexes out of range. Axis 0 is the fastest-varying (stride 1).

use crate::bitset::BitSet;

/// Geometry of the frame: sides, strides and neighbourhood offsets.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    sides: Vec<u32>,
    padded: Vec<usize>,
    strides: Vec<usize>,
    len: usize,
    around: Vec<Offset>,
}

/// A displacement within the 3^n − 1 neighbourhood of a cube.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Offset {
    /// The displacement, one entry per axis, each in {-1, 0, 1}.
    pub delta: Vec<i8>,
    /// How many entries are non-zero (1 = face, 2 = edge, ...).
    pub nonzero: u8,
    /// The index displacement inside the frame.
    pub step: isize,
}

impl Frame {
    /// The frame of a box with these sides. Callers validate the size first
    /// (`tactbench_schemas::scene::check_sides`).
    pub fn new(sides: &[u32]) -> Self {
        let padded: Vec<usize> = sides.iter().map(|&s| s as usize + 2).collect();
        let mut strides = Vec::with_capacity(padded.len());
        let mut len = 1usize;
        for &p in &padded {
            strides.push(len);
            len *= p;
        }
        let around = neighbourhood(&strides);
        Frame {
            sides: sides.to_vec(),
            padded,
            strides,
            len,
            around,
        }
    }

    pub fn dim(&self) -> usize {
        self.sides.len()
    }

    pub fn sides(&self) -> &[u32] {
        &self.sides
    }

    /// Number of cubes in the frame.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of cubes in the box itself.
    pub fn box_cells(&self) -> u64 {
        self.sides.iter().map(|&s| u64::from(s)).product()
    }

    pub fn stride(&self, axis: usize) -> usize {
        self.strides[axis]
    }

    /// The 3^n − 1 offsets around a cube, in a fixed order.
    pub fn around(&self) -> &[Offset] {
        &self.around
    }

    /// Index of a cube given by box coordinates, or `None` outside the frame.
    pub fn index(&self, coords: &[i64]) -> Option<usize> {
        let mut index = 0usize;
        for (axis, &c) in coords.iter().enumerate() {
            if c < -1 || c > i64::from(self.sides[axis]) {
                return None;
            }
            index += (c + 1) as usize * self.strides[axis];
        }
        Some(index)
    }

    /// Index of a cube inside the box (0-based unsigned coordinates).
    pub fn index_of_box_point(&self, point: &[u32]) -> usize {
        point
            .iter()
            .zip(&self.strides)
            .map(|(&c, &stride)| (c as usize + 1) * stride)
            .sum()
    }

    /// Box coordinates of a frame index.
    pub fn coords(&self, index: usize) -> Vec<i64> {
        let mut coords = vec![0; self.dim()];
        self.write_coords(index, &mut coords);
        coords
    }

    /// Box coordinates of a frame index, written into `out`.
    pub fn write_coords(&self, index: usize, out: &mut [i64]) {
        let mut rest = index;
        for (axis, &p) in self.padded.iter().enumerate() {
            out[axis] = (rest % p) as i64 - 1;
            rest /= p;
        }
    }

    /// Coordinate of one axis of a frame index.
    #[inline]
    pub fn coord(&self, index: usize, axis: usize) -> i64 {
        ((index / self.strides[axis]) % self.padded[axis]) as i64 - 1
    }

    /// Whether a cube lies inside the box (not in the padding layer).
    pub fn in_box(&self, index: usize) -> bool {
        (0..self.dim()).all(|axis| {
            let c = self.coord(index, axis);
            c >= 0 && c < i64::from(self.sides[axis])
        })
    }

    /// Whether a cube lies on the outer layer of the frame (its neighbourhood leaves it).
    pub fn on_rim(&self, index: usize) -> bool {
        (0..self.dim()).any(|axis| {
            let c = self.coord(index, axis);
            c == -1 || c == i64::from(self.sides[axis])
        })
    }

    /// The face neighbour of `index` along `axis` in direction `forward` (+1) or back
    /// (−1), or `None` when it leaves the frame.
    #[inline]
    pub fn step(&self, index: usize, axis: usize, forward: bool) -> Option<usize> {
        let c = self.coord(index, axis);
        if forward {
            (c < i64::from(self.sides[axis])).then(|| index + self.strides[axis])
        } else {
            (c > -1).then(|| index - self.strides[axis])
        }
    }

    /// The cube at `index + offset`, or `None` when it leaves the frame.
    pub fn offset(&self, index: usize, offset: &Offset) -> Option<usize> {
        for (axis, &d) in offset.delta.iter().enumerate() {
            if d == 0 {
                continue;
            }
            let c = self.coord(index, axis) + i64::from(d);
            if c < -1 || c > i64::from(self.sides[axis]) {
                return None;
            }
        }
        Some(index.wrapping_add_signed(offset.step))
    }

    /// The cubes whose coordinate on `axis` is `-1` (`upper == false`) or `side`
    /// (`upper == true`): one face of the frame's outer layer, built by runs of words.
    pub fn layer(&self, axis: usize, upper: bool) -> BitSet {
        let mut bits = BitSet::new(self.len);
        let run = self.strides[axis];
        let period = run * self.padded[axis];
        let first = if upper { period - run } else { 0 };
        let mut base = 0;
        while base < self.len {
            bits.set_range(base + first, base + first + run);
            base += period;
        }
        bits
    }

    /// The frame's outer layer: cubes with some coordinate at `-1` or `side`.
    pub fn rim(&self) -> BitSet {
        let mut rim = BitSet::new(self.len);
        for axis in 0..self.dim() {
            for upper in [false, true] {
                let layer = self.layer(axis, upper);
                for (word, add) in rim.words_mut().iter_mut().zip(layer.words()) {
                    *word |= add;
                }
            }
        }
        rim
    }

    /// All indices of cubes inside the box, ascending.
    pub fn box_indices(&self) -> impl Iterator<Item = usize> + '_ {
        let dim = self.dim();
        let mut point = vec![0u32; dim];
        let mut done = self.sides.contains(&0);
        std::iter::from_fn(move || {
            if done {
                return None;
            }
            let index = self.index_of_box_point(&point);
            done = true;
            for (axis, c) in point.iter_mut().enumerate() {
                *c += 1;
                if *c < self.sides[axis] {
                    done = false;
                    break;
                }
                *c = 0;
            }
            Some(index)
        })
    }
}

/// The 3^n − 1 offsets in odometer order over {-1, 0, 1}^n (axis 0 fastest).
fn neighbourhood(strides: &[usize]) -> Vec<Offset> {
    let dim = strides.len();
    let mut out = Vec::new();
    let mut delta = vec![-1i8; dim];
    loop {
        let nonzero = delta.iter().filter(|&&d| d != 0).count() as u8;
        if nonzero > 0 {
            let step = delta
                .iter()
                .zip(strides)
                .map(|(&d, &s)| d as isize * s as isize)
                .sum();
            out.push(Offset {
                delta: delta.clone(),
                nonzero,
                step,
            });
        }
        let mut axis = 0;
        loop {
            if axis == dim {
                return out;
            }
            if delta[axis] < 1 {
                delta[axis] += 1;
                break;
            }
            delta[axis] = -1;
            axis += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_and_coords_round_trip() {
        let frame = Frame::new(&[3, 4, 2]);
        assert_eq!(frame.len(), 5 * 6 * 4);
        for index in 0..frame.len() {
            assert_eq!(frame.index(&frame.coords(index)), Some(index));
        }
        assert_eq!(
            frame.index(&[3, 0, 0]),
            Some(frame.index(&[3, 0, 0]).unwrap())
        );
        assert_eq!(frame.index(&[4, 0, 0]), None);
        assert_eq!(frame.box_indices().count(), 24);
        assert!(frame
            .box_indices()
            .all(|i| frame.in_box(i) && !frame.on_rim(i)));
    }

    #[test]
    fn neighbourhood_has_three_to_the_n_minus_one_offsets() {
        for dim in 1..=5 {
            let frame = Frame::new(&vec![3; dim]);
            let around = frame.around();
            assert_eq!(around.len(), 3usize.pow(dim as u32) - 1);
            let faces = around.iter().filter(|o| o.nonzero == 1).count();
            assert_eq!(faces, 2 * dim);
        }
    }

    #[test]
    fn steps_stop_at_the_frame() {
        let frame = Frame::new(&[2, 2]);
        let corner = frame.index(&[-1, -1]).unwrap();
        assert_eq!(frame.step(corner, 0, false), None);
        assert_eq!(frame.step(corner, 0, true), frame.index(&[0, -1]));
    }

    #[test]
    fn layers_and_rim_match_coordinates() {
        for sides in [vec![3u32, 4, 2], vec![5], vec![2, 2, 2, 2], vec![70, 3]] {
            let frame = Frame::new(&sides);
            let rim = frame.rim();
            for index in 0..frame.len() {
                assert_eq!(rim.get(index), frame.on_rim(index), "{sides:?} {index}");
            }
            for (axis, &side) in sides.iter().enumerate() {
                let (low, high) = (frame.layer(axis, false), frame.layer(axis, true));
                for index in 0..frame.len() {
                    let c = frame.coord(index, axis);
                    assert_eq!(low.get(index), c == -1);
                    assert_eq!(high.get(index), c == i64::from(side));
                }
            }
        }
    }
}
