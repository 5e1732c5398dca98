//! The block-sparse pattern of the global matrices (stiffness, damping, mass): one 3×3 block for
//! every pair of slots that share an element or a spring, plus every diagonal block. Stored as scalar CSC
//! (what faer factors); a block's entries in one column are contiguous, so an element's 16
//! blocks are located once ([`BlockId`]) and refilled every step without any search.

use snare_engine::Mat3;
use snare_engine::Real;
use snare_engine::state::State;

/// Where one 3×3 block lives: its block column and its rank among that column's blocks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockId {
    col: u32,
    rank: u32,
}

/// Scalar CSC pattern with block structure, and the element → block map.
#[derive(Debug, Clone)]
pub struct BlockPattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// The slot-level pattern: slot column `j`'s block rows are
    /// `slot_rows[slot_ptr[j]..slot_ptr[j + 1]]`, ascending (one stream, not a `Vec` per slot:
    /// ~50 B a sphere less).
    slot_ptr: Vec<u32>,
    slot_rows: Vec<u32>,
    /// For each element, the block of slot pair `(k, m)` at `[k][m]`.
    pub element_blocks: Vec<[[BlockId; 4]; 4]>,
    /// For each spring, the block of end pair `(k, m)` at `[k][m]`.
    pub spring_blocks: Vec<[[BlockId; 2]; 2]>,
    /// The diagonal block of each slot.
    pub diagonal: Vec<BlockId>,
    fixed_entries: Vec<usize>,
    fixed_diagonal: Vec<usize>,
}

impl BlockPattern {
    /// The pattern of `state`'s elements, springs and slots.
    pub fn new(state: &State) -> Self {
        Self::with_couplings(state, &[])
    }

    /// The pattern of `state` plus blocks coupling each slot pair in `extra` (both ways):
    /// contacts, which come and go.
    pub fn with_couplings(state: &State, extra: &[(u32, u32)]) -> Self {
        let ns = state.n_slots();
        let mut block_rows: Vec<Vec<u32>> = (0..ns as u32).map(|s| vec![s]).collect();
        let couplings = state
            .elements
            .slots
            .iter()
            .map(|s| &s[..])
            .chain(state.springs.slots.iter().map(|s| &s[..]));
        for slots in couplings {
            for &i in slots {
                for &j in slots {
                    block_rows[j as usize].push(i);
                }
            }
        }
        for &(i, j) in extra {
            block_rows[j as usize].push(i);
            block_rows[i as usize].push(j);
        }
        for rows in &mut block_rows {
            rows.sort_unstable();
            rows.dedup();
        }
        let n = 3 * ns;
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for rows in &block_rows {
            for _ in 0..3 {
                for &i in rows {
                    row_idx.extend([3 * i as usize, 3 * i as usize + 1, 3 * i as usize + 2]);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let mut slot_ptr = Vec::with_capacity(ns + 1);
        slot_ptr.push(0);
        let mut slot_rows = Vec::with_capacity(block_rows.iter().map(Vec::len).sum());
        for rows in block_rows {
            slot_rows.extend(rows);
            slot_ptr.push(slot_rows.len() as u32);
        }
        let mut p = BlockPattern {
            n,
            col_ptr,
            row_idx,
            slot_ptr,
            slot_rows,
            element_blocks: Vec::new(),
            spring_blocks: Vec::new(),
            diagonal: Vec::new(),
            fixed_entries: Vec::new(),
            fixed_diagonal: Vec::new(),
        };
        p.element_blocks = state
            .elements
            .slots
            .iter()
            .map(|s| std::array::from_fn(|k| std::array::from_fn(|m| p.find(s[k], s[m]))))
            .collect();
        p.spring_blocks = state
            .springs
            .slots
            .iter()
            .map(|s| std::array::from_fn(|k| std::array::from_fn(|m| p.find(s[k], s[m]))))
            .collect();
        p.diagonal = (0..ns as u32).map(|s| p.find(s, s)).collect();
        for col in 0..n {
            for idx in p.col_ptr[col]..p.col_ptr[col + 1] {
                let row = p.row_idx[idx];
                if row == col && state.fixed[col] {
                    p.fixed_diagonal.push(idx);
                } else if state.fixed[row] || state.fixed[col] {
                    p.fixed_entries.push(idx);
                }
            }
        }
        p
    }

    /// The block of rows of slot `i` in the columns of slot `j`, if it is in the pattern.
    pub fn block(&self, i: u32, j: u32) -> Option<BlockId> {
        let rank = self.rows(j as usize).binary_search(&i).ok()?;
        Some(BlockId {
            col: j,
            rank: rank as u32,
        })
    }

    /// The block of rows of slot `i` in the columns of slot `j` (must be in the pattern).
    fn find(&self, i: u32, j: u32) -> BlockId {
        let rank = self
            .rows(j as usize)
            .binary_search(&i)
            .expect("block in pattern");
        BlockId {
            col: j,
            rank: rank as u32,
        }
    }

    /// The block rows of slot column `j`, ascending.
    fn rows(&self, j: usize) -> &[u32] {
        &self.slot_rows[self.slot_ptr[j] as usize..self.slot_ptr[j + 1] as usize]
    }

    /// Dimension (scalar DOFs).
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Number of stored scalar entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Column pointers of the scalar CSC pattern.
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// Row indices of the scalar CSC pattern.
    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// `values[block] += m`.
    #[inline]
    pub fn add(&self, values: &mut [Real], b: BlockId, m: &Mat3) {
        for c in 0..3 {
            let start = self.col_ptr[3 * b.col as usize + c] + 3 * b.rank as usize;
            let col = m.col(c);
            values[start] += col.x;
            values[start + 1] += col.y;
            values[start + 2] += col.z;
        }
    }

    /// Replace the rows and columns of fixed DOFs by those of the identity (scaled by `diag`),
    /// so a solve leaves them unchanged.
    pub fn apply_fixed(&self, values: &mut [Real], diag: Real) {
        for &i in &self.fixed_entries {
            values[i] = 0.0;
        }
        for &i in &self.fixed_diagonal {
            values[i] = diag;
        }
    }

    /// The slot-level pattern `(col_ptr, row_idx)`: one entry per block.
    pub fn slot_pattern(&self) -> (Vec<usize>, Vec<usize>) {
        let widen = |v: &[u32]| v.iter().map(|&i| i as usize).collect();
        (widen(&self.slot_ptr), widen(&self.slot_rows))
    }

    /// The slot-level values, in [`slot_pattern`](Self::slot_pattern)'s order, of a matrix of
    /// the form `m ⊗ I₃` (the mass matrix: every block a multiple of the identity, fixed slots
    /// included) from its full `values`: `m` read from each block's (x, x) entry.
    pub fn scalar_part(&self, values: &[Real]) -> Vec<Real> {
        (0..self.slot_ptr.len() - 1)
            .flat_map(|s| (0..self.rows(s).len()).map(move |rank| (s, rank)))
            .map(|(s, rank)| values[self.col_ptr[3 * s] + 3 * rank])
            .collect()
    }

    /// Whether every block is on the diagonal (no element or spring couples two slots: a
    /// scene of spheres and point masses only, before contact couplings).
    pub fn is_block_diagonal(&self) -> bool {
        self.slot_ptr.windows(2).all(|w| w[1] - w[0] == 1)
    }

    /// `y = M x` for a mass matrix `M = m ⊗ I₃` in this pattern (every block a multiple of the
    /// identity, see [`scalar_part`](Self::scalar_part)): one multiply per block and coordinate
    /// from each block's (x, x) entry, a third of [`mul`](Self::mul)'s and a ninth of its
    /// index reads (the implicit steppers form `M q̈` every Newton iteration).
    pub fn mul_mass(&self, values: &[Real], x: &[Real], y: &mut [Real]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for s in 0..self.slot_ptr.len() - 1 {
            let rows = self.rows(s);
            let start = self.col_ptr[3 * s];
            let xs = [x[3 * s], x[3 * s + 1], x[3 * s + 2]];
            for (rank, &i) in rows.iter().enumerate() {
                let m = values[start + 3 * rank];
                let y = &mut y[3 * i as usize..3 * i as usize + 3];
                y[0] += m * xs[0];
                y[1] += m * xs[1];
                y[2] += m * xs[2];
            }
        }
    }

    /// `y = A x` for a matrix with this pattern.
    pub fn mul(&self, values: &[Real], x: &[Real], y: &mut [Real]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for (col, &xc) in x.iter().enumerate() {
            for idx in self.col_ptr[col]..self.col_ptr[col + 1] {
                y[self.row_idx[idx]] += values[idx] * xc;
            }
        }
    }
}
