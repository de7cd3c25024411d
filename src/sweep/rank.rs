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

/// How feasible grasps are ordered in a report ([`super::SweepReport::rank_by`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum RankRule {
    /// By cost `J` (1/m), ties by index: the paper's rule.
    #[default]
    Cost,
    /// By cost, ties (grasps whose motion never comes within `delta` of an obstacle
    /// cost exactly 0) by the generator's score, higher first; grasps without a score
    /// after those with one.
    CostThenScore,
    /// By `J - score_weight * score` (1/m), lower first; every feasible grasp needs a
    /// score.
    Weighted { score_weight: f64 },
}

impl std::str::FromStr for RankRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cost" => Ok(RankRule::Cost),
            "cost-then-score" => Ok(RankRule::CostThenScore),
            _ => match s.strip_prefix("weighted:").map(str::parse::<f64>) {
                Some(Ok(w)) if w.is_finite() && w >= 0.0 => {
                    Ok(RankRule::Weighted { score_weight: w })
                }
                Some(_) => Err(format!(
                    "'{s}': the weight of weighted:W is a finite number >= 0 (1/m per unit of score)"
                )),
                None => Err(format!(
                    "'{s}': give cost, cost-then-score or weighted:W (cost - W * score)"
                )),
            },
        }
    }
}

impl super::SweepReport {
    /// Order the feasible grasps by `rule` (`ranking` and `best`); errors when the
    /// rule needs a generator score a feasible grasp lacks.
    pub fn rank_by(&mut self, rule: RankRule) -> Result<(), String> {
        let mut order: Vec<usize> = self.ranking.clone();
        order.sort_unstable();
        let at: rustc_hash::FxHashMap<usize, usize> = self
            .grasps
            .iter()
            .enumerate()
            .map(|(k, g)| (g.index, k))
            .collect();
        let by_index = |i: usize| &self.grasps[at[&i]];
        let cost = |i: usize| by_index(i).cost.unwrap_or(f64::INFINITY);
        let score = |i: usize| by_index(i).generator_score;
        match rule {
            RankRule::Cost => {
                order.sort_by(|a, b| cost(*a).total_cmp(&cost(*b)).then(a.cmp(b)));
            }
            RankRule::CostThenScore => order.sort_by(|a, b| {
                let s = |i: usize| score(i).unwrap_or(f64::NEG_INFINITY);
                cost(*a)
                    .total_cmp(&cost(*b))
                    .then(s(*b).total_cmp(&s(*a)))
                    .then(a.cmp(b))
            }),
            RankRule::Weighted { score_weight } => {
                if let Some(i) = order.iter().find(|i| score(**i).is_none()) {
                    return Err(format!(
                        "grasp {} ('{}') has no generator score: weighted ranking needs one for every feasible grasp",
                        i + 1,
                        by_index(*i).name
                    ));
                }
                let key = |i: usize| cost(i) - score_weight * score(i).unwrap_or(0.0);
                order.sort_by(|a, b| key(*a).total_cmp(&key(*b)).then(a.cmp(b)));
            }
        }
        self.best = order.first().copied();
        self.ranking = order;
        Ok(())
    }
}
