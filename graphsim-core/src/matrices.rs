//! Fundamental cutset and circuit matrices, held sparse, viewed dense through nalgebra.
//!
//! With the edges split into tree branches and chords, each chord closes one
//! fundamental circuit through the tree and each branch splits the tree into two
//! parts, giving one fundamental cutset. Entries are −1, 0 or +1. With the columns
//! ordered branches-then-chords, B = [B_T | I] and Q = [I | −B_Tᵀ], so Q·Bᵀ = 0 by
//! construction; the tests also check both against the incidence matrix.

use nalgebra::DMatrix;

/// A matrix of −1/0/+1 entries stored row by row as (column, sign) pairs.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct SignedMatrix {
    pub rows: Vec<Vec<(usize, i8)>>,
    pub columns: usize,
}

impl SignedMatrix {
    pub fn dense(&self) -> DMatrix<i32> {
        let mut m = DMatrix::zeros(self.rows.len(), self.columns);
        for (r, row) in self.rows.iter().enumerate() {
            for &(c, s) in row {
                m[(r, c)] = i32::from(s);
            }
        }
        m
    }

    /// Row `r` as a dense vector of signs over all columns.
    pub fn dense_row(&self, r: usize) -> Vec<i8> {
        let mut row = vec![0; self.columns];
        for &(c, s) in &self.rows[r] {
            row[c] = s;
        }
        row
    }

    pub fn nonzeros(&self) -> usize {
        self.rows.iter().map(Vec::len).sum()
    }
}

/// The tree's circuit and cutset matrices. Columns are edges in model order.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct FundamentalMatrices {
    /// One row per chord, in cotree order: Σ B[c][e] · across_e = 0.
    pub circuit: SignedMatrix,
    /// One row per branch, in tree order: Σ Q[b][e] · through_e = 0.
    pub cutset: SignedMatrix,
}

/// One edge as the matrix builder needs it: endpoints as node indices.
#[derive(Debug, Clone, Copy)]
pub struct Endpoints {
    pub from: usize,
    pub to: usize,
}

/// Builds both matrices from the edge list and a spanning forest given by its branches.
///
/// Each chord's circuit is found by walking the tree from both ends to their lowest
/// common ancestor, so the work is the sum of the circuit lengths, not a dense inverse.
pub fn fundamental_matrices(
    node_count: usize,
    edges: &[Endpoints],
    branches: &[usize],
    chords: &[usize],
) -> FundamentalMatrices {
    let forest = RootedForest::new(node_count, edges, branches);
    let branch_row: Vec<Option<usize>> = {
        let mut rows = vec![None; edges.len()];
        for (r, &b) in branches.iter().enumerate() {
            rows[b] = Some(r);
        }
        rows
    };
    let mut circuit_rows = Vec::with_capacity(chords.len());
    let mut cutset_rows: Vec<Vec<(usize, i8)>> = branches.iter().map(|&b| vec![(b, 1)]).collect();
    for &c in chords {
        let e = edges[c];
        // Around the loop: the chord from `from` to `to`, then the tree path from `to`
        // back to `from`. A branch walked along its orientation adds its drop, against it
        // subtracts it, and the drops sum to zero.
        let mut row = vec![(c, 1i8)];
        for (b, sign) in forest.path(e.to, e.from, edges) {
            row.push((b, sign));
            let r = branch_row[b].expect("path edges are branches");
            cutset_rows[r].push((c, -sign));
        }
        row.sort_unstable_by_key(|&(col, _)| col);
        circuit_rows.push(row);
    }
    for row in &mut cutset_rows {
        row.sort_unstable_by_key(|&(col, _)| col);
    }
    FundamentalMatrices {
        circuit: SignedMatrix {
            rows: circuit_rows,
            columns: edges.len(),
        },
        cutset: SignedMatrix {
            rows: cutset_rows,
            columns: edges.len(),
        },
    }
}

/// A spanning forest rooted at the first node of each tree, with parent links.
struct RootedForest {
    parent_edge: Vec<Option<usize>>,
    parent: Vec<usize>,
    depth: Vec<usize>,
}

impl RootedForest {
    fn new(node_count: usize, edges: &[Endpoints], branches: &[usize]) -> RootedForest {
        let mut adjacency: Vec<Vec<(usize, usize)>> = vec![Vec::new(); node_count];
        for &b in branches {
            let e = edges[b];
            adjacency[e.from].push((e.to, b));
            adjacency[e.to].push((e.from, b));
        }
        let mut parent_edge = vec![None; node_count];
        let mut parent: Vec<usize> = (0..node_count).collect();
        let mut depth = vec![0; node_count];
        let mut seen = vec![false; node_count];
        let mut queue = std::collections::VecDeque::new();
        for root in 0..node_count {
            if seen[root] {
                continue;
            }
            seen[root] = true;
            queue.push_back(root);
            while let Some(n) = queue.pop_front() {
                for &(m, b) in &adjacency[n] {
                    if !seen[m] {
                        seen[m] = true;
                        parent[m] = n;
                        parent_edge[m] = Some(b);
                        depth[m] = depth[n] + 1;
                        queue.push_back(m);
                    }
                }
            }
        }
        RootedForest {
            parent_edge,
            parent,
            depth,
        }
    }

    /// The branches on the tree path from `start` to `end`, each with +1 where the walk
    /// goes along the branch's orientation and −1 where it goes against it.
    fn path(&self, start: usize, end: usize, edges: &[Endpoints]) -> Vec<(usize, i8)> {
        let (mut a, mut b) = (start, end);
        let mut from_start = Vec::new();
        let mut from_end = Vec::new();
        while a != b {
            if self.depth[a] >= self.depth[b] {
                let e = self.parent_edge[a].expect("nodes of one tree meet at a common ancestor");
                // Walking a → parent(a).
                let sign = if edges[e].from == a { 1 } else { -1 };
                from_start.push((e, sign));
                a = self.parent[a];
            } else {
                let e = self.parent_edge[b].expect("nodes of one tree meet at a common ancestor");
                // This stretch is walked parent(b) → b.
                let sign = if edges[e].to == b { 1 } else { -1 };
                from_end.push((e, sign));
                b = self.parent[b];
            }
        }
        from_start.extend(from_end.into_iter().rev());
        from_start
    }
}
