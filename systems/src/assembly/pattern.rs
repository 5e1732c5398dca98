//! The block-sparse pattern of the global matrices (stiffness, damping, mass): one 3×3 block for
//! every pair of slots that share an element or a spring or are rings of one drawstring or the ends of a tether, plus
//! every diagonal block. Stored as scalar CSC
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
        // One tension round a drawstring's loop couples every pair of its rings.
        if let Some(d) = &state.drawstring {
            for &i in &d.slots {
                for &j in &d.slots {
                    block_rows[j as usize].push(i);
                }
            }
        }
        // A tether couples its chaser and its knot.
        if let Some(t) = &state.tether {
            let [a, b] = t.slots;
            block_rows[a as usize].push(b);
            block_rows[b as usize].push(a);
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
        let mut slot_ptr = Vec::with_capacity(ns + 1);
        slot_ptr.push(0);
        let mut slot_rows = Vec::with_capacity(block_rows.iter().map(Vec::len).sum());
        for rows in block_rows {
            slot_rows.extend(rows);
            slot_ptr.push(slot_rows.len() as u32);
        }
        let mut p = BlockPattern {
            n,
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
        let (mut fixed_diagonal, mut fixed_entries) = (vec![], vec![]);
        for (row, col, idx) in p.entries() {
            if row == col && state.fixed[col] {
                fixed_diagonal.push(idx);
            } else if state.fixed[row] || state.fixed[col] {
                fixed_entries.push(idx);
            }
        }
        (p.fixed_diagonal, p.fixed_entries) = (fixed_diagonal, fixed_entries);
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

    /// Number of stored scalar entries (nine per block).
    pub fn nnz(&self) -> usize {
        9 * self.slot_rows.len()
    }

    /// Where scalar column `col` (coordinate `col % 3` of slot `col / 3`) starts in the values:
    /// the scalar CSC layout, derived from the slot-level pattern instead of stored (its column
    /// pointers and row indices were ~100 B a sphere): every earlier slot's columns hold 9
    /// entries a block, each of this slot's columns 3 a block.
    #[inline]
    pub fn column_start(&self, col: usize) -> usize {
        let (s, c) = (col / 3, col % 3);
        let (start, end) = (self.slot_ptr[s] as usize, self.slot_ptr[s + 1] as usize);
        9 * start + 3 * c * (end - start)
    }

    /// Every stored entry as `(row, col, index)`, in the scalar CSC order (column by column,
    /// rows ascending).
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        (0..self.n).flat_map(move |col| {
            let start = self.column_start(col);
            let rows = self.rows(col / 3).iter().enumerate();
            rows.flat_map(move |(rank, &i)| {
                (0..3).map(move |a| (3 * i as usize + a, col, start + 3 * rank + a))
            })
        })
    }

    /// The scalar CSC pattern `(col_ptr, row_idx)`, what faer factors.
    pub fn scalar_csc(&self) -> (Vec<usize>, Vec<usize>) {
        let col_ptr = (0..=self.n)
            .map(|col| match col {
                col if col == self.n => self.nnz(),
                col => self.column_start(col),
            })
            .collect();
        (col_ptr, self.entries().map(|(row, _, _)| row).collect())
    }

    /// `values[block] += m`.
    #[inline]
    pub fn add(&self, values: &mut [Real], b: BlockId, m: &Mat3) {
        // Each of the slot's columns holds 3 entries a block.
        let (slot, rank) = (b.col as usize, b.rank as usize);
        let (first, len) = (
            self.column_start(3 * slot) + 3 * rank,
            self.rows(slot).len(),
        );
        for c in 0..3 {
            let start = first + 3 * c * len;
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
            .map(|(s, rank)| values[self.column_start(3 * s) + 3 * rank])
            .collect()
    }

    /// Where block `b` is among the slot-level values ([`scalar_part`](Self::scalar_part)).
    pub fn slot_index(&self, b: BlockId) -> usize {
        (self.slot_ptr[b.col as usize] + b.rank) as usize
    }

    /// Whether every block is on the diagonal (no element or spring couples two slots: a
    /// scene of spheres and point masses only, before contact couplings).
    pub fn is_block_diagonal(&self) -> bool {
        self.slot_ptr.windows(2).all(|w| w[1] - w[0] == 1)
    }

    /// `y = M x` for a mass matrix `M = m ⊗ I₃` in this pattern (every block a multiple of the
    /// identity) from `m`, its slot-level values ([`scalar_part`](Self::scalar_part)): one
    /// multiply per block and coordinate, a third of [`mul`](Self::mul)'s, read in one stream
    /// from a ninth of the memory (the implicit steppers form `M q̈` every Newton iteration:
    /// from the blocks' (x, x) entries, a stride of three through the whole matrix, it was
    /// 3.5 % slower on the 64-element Exudyn cantilever). `M` is symmetric, so slot `s`'s
    /// column is its row: `y_s = Σ_i m_is x_i` is summed in registers, over `i` ascending (a
    /// scatter down the columns stored and reloaded `y_i` once per term, a chain through
    /// memory: this is the Newton iteration's `integrate` stage −12 % at 64 elements, h =
    /// 1e-3 s, min of 15). `m_is` and `m_si` may differ in the last bit (an element mass's
    /// products are formed in either order), so `M x` moved at round-off (1e-14 relative)
    /// against the scatter; the explicit steps never form it (only reported energies do).
    pub fn mul_mass(&self, m: &[Real], x: &[Real], y: &mut [Real]) {
        let (x, y) = (x.as_chunks::<3>().0, y.as_chunks_mut::<3>().0);
        for (s, ys) in y.iter_mut().enumerate().take(self.slot_ptr.len() - 1) {
            let span = self.slot_ptr[s] as usize..self.slot_ptr[s + 1] as usize;
            let mut acc = [0.0; 3];
            for (&i, &m) in self.slot_rows[span.clone()].iter().zip(&m[span]) {
                let x = &x[i as usize];
                acc[0] += m * x[0];
                acc[1] += m * x[1];
                acc[2] += m * x[2];
            }
            *ys = acc;
        }
    }

    /// `y = A x` for a matrix with this pattern, block by block (each `y` entry takes its
    /// terms in ascending columns, as a scalar CSC product would).
    pub fn mul(&self, values: &[Real], x: &[Real], y: &mut [Real]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for s in 0..self.slot_ptr.len() - 1 {
            let starts: [usize; 3] = std::array::from_fn(|c| self.column_start(3 * s + c));
            for (rank, &i) in self.rows(s).iter().enumerate() {
                let y = &mut y[3 * i as usize..3 * i as usize + 3];
                for (c, start) in starts.iter().enumerate() {
                    let (xc, v) = (
                        x[3 * s + c],
                        &values[start + 3 * rank..start + 3 * rank + 3],
                    );
                    for (y, v) in y.iter_mut().zip(v) {
                        *y += v * xc;
                    }
                }
            }
        }
    }
}
