//! Ranking: the best branch of each grasp, and the grasps best first.

use crate::cost::RowCost;

/// Whether branch row `a` beats `b`, the best of its grasp so far in branch order:
/// a lower cost (so ties keep the lower branch). The one rule for the best branch.
pub(super) fn beats(a: &RowCost, b: &RowCost) -> bool {
    a.cost < b.cost
}

/// The best of one grasp's branch rows `costs`, in branch order ([`best_rows`]'s rule).
pub(crate) fn best_branch(costs: &[RowCost]) -> Option<usize> {
    (0..costs.len()).reduce(|b, r| if beats(&costs[r], &costs[b]) { r } else { b })
}

/// For each grasp, the batch row of its best branch (lowest cost; ties: lower branch).
pub fn best_rows(
    n_grasps: usize,
    rows_index: &[(usize, usize)],
    costs: &[RowCost],
) -> Vec<Option<usize>> {
    let mut best: Vec<Option<usize>> = vec![None; n_grasps];
    for (r, (g, _)) in rows_index.iter().enumerate() {
        if best[*g].is_none_or(|b| beats(&costs[r], &costs[b])) {
            best[*g] = Some(r);
        }
    }
    best
}

/// The first of [`ranking`], by one scan instead of a sort: what a live frame needs.
pub fn best_grasp(best: &[Option<usize>], costs: &[RowCost]) -> Option<usize> {
    let mut top: Option<(f64, usize)> = None;
    for (g, r) in best.iter().enumerate() {
        if let Some(r) = r {
            let c = costs[*r].cost;
            // strictly lower wins: ties keep the lower index, as the ranking's sort does
            if top.is_none_or(|(t, _)| c.total_cmp(&t).is_lt()) {
                top = Some((c, g));
            }
        }
    }
    top.map(|t| t.1)
}

/// Feasible grasps, best first (ties by index).
pub fn ranking(best: &[Option<usize>], costs: &[RowCost]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..best.len()).filter(|g| best[*g].is_some()).collect();
    let cost = |g: usize| best[g].map(|r| costs[r].cost).unwrap_or(f64::INFINITY);
    order.sort_by(|a, b| cost(*a).total_cmp(&cost(*b)).then(a.cmp(b)));
    order
}
