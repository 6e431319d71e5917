//! The structural check of the assembled system: is G + αC singular for
//! every value its elements could stamp? Two ideal pressure sources on one
//! junction, an ideal source into an open end (p = 0 is an ideal source too)
//! or into ground, or a loop of ideal sources pass every topology rule and
//! made faer fail (or a NaN appear) at run time; here they are found from
//! the declared entries alone, before any value is stamped.
//!
//! Method: a square matrix whose every nonzero lies in a pattern is
//! singular for all values iff the pattern's bipartite graph (rows =
//! equations, columns = unknowns) has no perfect matching (Frobenius–König;
//! Duff, "On algorithms for obtaining a maximum transversal", ACM TOMS 7,
//! 1981). In modified nodal analysis row u is the equation unknown u owns:
//! Kirchhoff's current law at a junction, or an element's own constitutive
//! equation, so every row has a node (or a junction) to name. An equation
//! left unmatched by a maximum matching lies in a set of k equations that
//! involve only k − 1 unknowns (Hall's condition fails): that set, found by
//! alternating paths from the unmatched row, is what the message lists. The
//! entries checked are those the elements declare (the pattern's added
//! diagonals carry no value), so a graph this refuses could not run, and
//! one it accepts may still be singular for particular values (a zero
//! that cancels), which the solver then reports.

use crate::element::{Unknown, UnknownInfo};
use crate::error::{Diagnostic, LoadError};
use crate::graph::{Graph, PortRef};

/// Diagnostics beyond this many would repeat the same fault.
const MAX_REPORTED: usize = 20;

/// "the junction of `a.x` and `b.y`" for each junction of `graph`.
pub(crate) fn junction_phrases(graph: &Graph) -> Vec<String> {
    graph
        .junctions
        .iter()
        .map(|j| {
            let ports: Vec<String> = j
                .iter()
                .filter_map(|p| match p {
                    PortRef::Port { node, port } => Some(format!("`{}.{}`", graph.nodes[*node].name, graph.nodes[*node].info.ports[*port].name)),
                    _ => None,
                })
                .collect();
            match ports.len() {
                0 => "a junction".to_string(),
                1 => format!("the junction of {}", ports[0]),
                n => format!("the junction of {} and {}", ports[..n - 1].join(", "), ports[n - 1]),
            }
        })
        .collect()
}

/// Refuses a structurally singular system, naming the user's nodes.
/// `unknowns[0]` is ground; `junction_of[u]` is the junction (index into
/// `graph.junctions`) whose pressure unknown `u` is, if it is one.
pub(crate) fn check(graph: &Graph, unknowns: &[UnknownInfo], entries: &[(Unknown, Unknown)], junction_of: &[Option<usize>]) -> Result<(), LoadError> {
    let n = unknowns.len();
    let rows = row_lists(n, entries);
    let (row_match, col_match) = maximum_matching(n, &rows);
    let phrases = junction_phrases(graph);
    let mut covered = vec![false; n];
    let mut diagnostics = Vec::new();
    for r0 in 1..n {
        if row_match[r0].is_some() || covered[r0] || diagnostics.len() == MAX_REPORTED {
            continue;
        }
        let (hall_rows, hall_cols) = hall_set(r0, &rows, &col_match);
        for &r in &hall_rows {
            covered[r] = true;
        }
        let who = |u: usize| match (unknowns[u].element, junction_of[u]) {
            (Some(e), _) => Who::Node(e),
            (None, Some(j)) => Who::Junction(j),
            (None, None) => Who::Other,
        };
        let describe = |u: usize| match who(u) {
            Who::Node(e) => format!("`{}` of `{}`", unknowns[u].name, graph.nodes[e].name),
            Who::Junction(j) => format!("the pressure at {}", phrases[j]),
            Who::Other => format!("`{}`", unknowns[u].name),
        };
        // Row u is the equation unknown u owns: an element's own, or the flow balance at a junction.
        let equation = |u: usize| match who(u) {
            Who::Node(e) => format!("the `{}` equation of `{}`", unknowns[u].name, graph.nodes[e].name),
            Who::Junction(j) => format!("the flow balance at {}", phrases[j]),
            Who::Other => format!("the `{}` equation", unknowns[u].name),
        };
        let mut nodes: Vec<usize> = hall_rows.iter().filter_map(|&r| match who(r) {
            Who::Node(e) => Some(e),
            _ => None,
        }).collect();
        nodes.dedup();
        let first = nodes.first().map(|&e| &graph.nodes[e]);
        let message = if hall_cols.is_empty() {
            format!(
                "{} involves no unknown: every port it constrains is on ground, so the system has no solution (an ideal pressure source connected to `ground` holds nothing)",
                equation(r0)
            )
        } else {
            let eqs: Vec<String> = hall_rows.iter().map(|&r| equation(r)).collect();
            let cols: Vec<String> = hall_cols.iter().map(|&c| describe(c)).collect();
            format!(
                "the system is singular: {} equations ({}) determine only {} unknown{} ({}); two ideal constraints hold the same pressure (two pressure sources on one junction, or a pressure source into an open end); put an impedance between them or keep one",
                hall_rows.len(),
                eqs.join("; "),
                hall_cols.len(),
                if hall_cols.len() == 1 { "" } else { "s" },
                cols.join("; ")
            )
        };
        diagnostics.push(Diagnostic {
            file: graph.file.clone(),
            line: first.map_or(0, |n| n.line),
            col: first.map_or(0, |n| n.col),
            node: first.map(|n| n.name.clone()),
            field: None,
            message,
        });
    }
    if diagnostics.is_empty() {
        Ok(())
    } else {
        Err(LoadError { diagnostics })
    }
}

enum Who {
    Node(usize),
    Junction(usize),
    Other,
}

/// Each row's columns (ground left out, duplicates removed), diagonal first
/// when present so the greedy pass matches most rows to themselves.
fn row_lists(n: usize, entries: &[(Unknown, Unknown)]) -> Vec<Vec<usize>> {
    let mut rows = vec![Vec::new(); n];
    for &(r, c) in entries {
        if !r.is_ground() && !c.is_ground() {
            rows[r.index()].push(c.index());
        }
    }
    for (r, cols) in rows.iter_mut().enumerate() {
        cols.sort_unstable_by_key(|&c| (c != r, c));
        cols.dedup();
    }
    rows
}

/// A maximum matching of rows to columns (1..n): a greedy pass, then one
/// augmenting-path search per unmatched row, iterative so a long chain of
/// sections cannot overflow the stack. (row → column, column → row).
fn maximum_matching(n: usize, rows: &[Vec<usize>]) -> (Vec<Option<usize>>, Vec<Option<usize>>) {
    let mut row_match = vec![None; n];
    let mut col_match: Vec<Option<usize>> = vec![None; n];
    for r in 1..n {
        if let Some(&c) = rows[r].iter().find(|&&c| col_match[c].is_none()) {
            row_match[r] = Some(c);
            col_match[c] = Some(r);
        }
    }
    let mut seen = vec![usize::MAX; n];
    for r0 in 1..n {
        if row_match[r0].is_some() {
            continue;
        }
        // Depth-first over alternating paths: (row, next column index to try).
        let mut stack: Vec<(usize, usize)> = vec![(r0, 0)];
        let mut via: Vec<usize> = Vec::new();
        while let Some(&mut (r, ref mut k)) = stack.last_mut() {
            let Some(&c) = rows[r].get(*k) else {
                stack.pop();
                via.pop();
                continue;
            };
            *k += 1;
            if seen[c] == r0 {
                continue;
            }
            seen[c] = r0;
            via.push(c);
            match col_match[c] {
                Some(next) => stack.push((next, 0)),
                None => {
                    // Flip the path: each row on the stack takes the column it reached.
                    for (&(row, _), &col) in stack.iter().zip(&via) {
                        row_match[row] = Some(col);
                        col_match[col] = Some(row);
                    }
                    break;
                }
            }
        }
    }
    (row_match, col_match)
}

/// The rows reachable from the unmatched row `r0` by alternating paths, and
/// their columns: k rows with k − 1 columns, every column matched inside.
fn hall_set(r0: usize, rows: &[Vec<usize>], col_match: &[Option<usize>]) -> (Vec<usize>, Vec<usize>) {
    let mut hall_rows = vec![r0];
    let mut hall_cols: Vec<usize> = Vec::new();
    let mut in_cols = std::collections::HashSet::new();
    let mut i = 0;
    while i < hall_rows.len() {
        for &c in &rows[hall_rows[i]] {
            if in_cols.insert(c) {
                hall_cols.push(c);
                // Maximum: a column reached from an unmatched row is matched.
                if let Some(r) = col_match[c] {
                    hall_rows.push(r);
                }
            }
        }
        i += 1;
    }
    (hall_rows, hall_cols)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(pairs: &[(u32, u32)]) -> Vec<(Unknown, Unknown)> {
        pairs.iter().map(|&(r, c)| (Unknown(r), Unknown(c))).collect()
    }

    /// Rank by hand: a 3×3 pattern with a full diagonal after one augmentation
    /// (row 1 only reaches column 2, row 2 reaches 1 and 2).
    #[test]
    fn when_a_pattern_needs_an_augmenting_path_expect_full_matching() {
        let rows = row_lists(4, &entries(&[(1, 2), (2, 2), (2, 1), (3, 3)]));
        let (rm, _) = maximum_matching(4, &rows);
        assert_eq!(rm[1..].to_vec(), vec![Some(2), Some(1), Some(3)]);
    }

    /// Two ideal sources on one junction (unknown 1; sources' flows 2 and 3):
    /// KCL {2, 3}, both branch rows {1}. Rank 2 of 3; the Hall set is the two
    /// branch rows over the one junction column.
    #[test]
    fn when_two_rows_hold_one_column_expect_that_hall_set() {
        let rows = row_lists(4, &entries(&[(1, 2), (1, 3), (2, 1), (3, 1)]));
        let (rm, cm) = maximum_matching(4, &rows);
        let unmatched: Vec<usize> = (1..4).filter(|&r| rm[r].is_none()).collect();
        assert_eq!(unmatched.len(), 1);
        let (hr, hc) = hall_set(unmatched[0], &rows, &cm);
        let mut hr = hr;
        hr.sort_unstable();
        assert_eq!((hr, hc), (vec![2, 3], vec![1]));
    }
}
