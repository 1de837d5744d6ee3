"""Mutants of notebook 05: the IMP per-round fraction, row scores, the mask of a round, slicing a ticket."""

import math

import torch


# ---------------------------------------------------------------------- the per-round fraction (Eq. 3.60)
def fraction_exponent_R(zeta, rounds):
    """The wrong IMP exponent: (1 - zeta)^R instead of (1 - zeta)^(1/R)."""
    return 1.0 - (1.0 - zeta) ** rounds


def fraction_linear(zeta, rounds):
    """Splits zeta evenly over the rounds, as if pruning did not compound."""
    return zeta / rounds


def fraction_survivors(zeta, rounds):
    """Returns the surviving fraction per round, 1 - q."""
    return (1.0 - zeta) ** (1.0 / rounds)


def fraction_root_of_zeta(zeta, rounds):
    """Takes the R-th root of zeta itself."""
    return zeta ** (1.0 / rounds)


# ---------------------------------------------------------------------- row scores (Eq. 3.59 with the bias)
def scores_over_columns(weight, bias):
    """Norms of the columns of [W | b] (one per input) instead of its rows."""
    return torch.linalg.vector_norm(torch.cat((weight, bias[:, None]), dim=1), dim=0)


def scores_without_bias(weight, bias):
    """Eq. 3.59 alone: forgets the bias that Algorithm 4.4 (line 17) folds in."""
    return torch.linalg.vector_norm(weight, dim=1)


def scores_squared(weight, bias):
    """The squared norm (no square root)."""
    return (weight**2).sum(dim=1) + bias**2


def scores_bias_added(weight, bias):
    """Adds |b| to the row norm instead of combining in quadrature."""
    return torch.linalg.vector_norm(weight, dim=1) + bias.abs()


def scores_l1(weight, bias):
    """The L1 norm of the row."""
    return weight.abs().sum(dim=1) + bias.abs()


# ---------------------------------------------------------------------- the mask of one round
def _remove_lowest(scores, mask, k, alive_only=True, highest=False):
    ranked_scores = torch.where(mask > 0, scores, torch.full_like(scores, math.inf)) if alive_only else scores
    order = torch.argsort(-scores if highest else ranked_scores, stable=True)
    if highest:
        order = order[mask[order] > 0]
    new = mask.clone()
    new[order[:k]] = 0.0
    return new


def mask_floor(scores, mask, q):
    """floor instead of ceil: removes one unit too few whenever q |A| is not a whole number."""
    alive = int(mask.sum())
    return _remove_lowest(scores, mask, min(math.floor(q * alive), alive - 1))


def mask_count_from_all_units(scores, mask, q):
    """Takes the fraction of all n units instead of the alive ones."""
    alive = int(mask.sum())
    return _remove_lowest(scores, mask, min(math.ceil(q * mask.numel()), alive - 1))


def mask_prunes_highest(scores, mask, q):
    """Removes the highest scores instead of the lowest."""
    alive = int(mask.sum())
    return _remove_lowest(scores, mask, min(math.ceil(q * alive), alive - 1), highest=True)


def mask_ignores_dead_rows(scores, mask, q):
    """Ranks every row, so already pruned rows with low scores are 'removed' again."""
    alive = int(mask.sum())
    return _remove_lowest(scores, mask, min(math.ceil(q * alive), alive - 1), alive_only=False)


def mask_removes_the_last_unit(scores, mask, q):
    """Forgets that at least one unit must survive."""
    return _remove_lowest(scores, mask, math.ceil(q * int(mask.sum())))


# ---------------------------------------------------------------------- slicing a ticket (Eq. 4.11)
def slice_rows_only(W1, b1, W2, b2, W3, b3, keep1, keep2):
    """Slices each layer's own rows but never the next layer's columns."""
    return W1[keep1], b1[keep1], W2[keep2], b2[keep2], W3, b3


def slice_next_layer_rows(W1, b1, W2, b2, W3, b3, keep1, keep2):
    """Removes layer 1's units from the rows of the next layer instead of its columns."""
    return W1[keep1], b1[keep1], W2[keep1], b2[keep2], W3[:, keep2], b3


def slice_swapped(W1, b1, W2, b2, W3, b3, keep1, keep2):
    """Selects W2's rows by layer 1's survivors and its columns by layer 2's."""
    return W1[keep1], b1[keep1], W2[keep1][:, keep2], b2[keep2], W3[:, keep2], b3


def slice_forgets_the_bias(W1, b1, W2, b2, W3, b3, keep1, keep2):
    """Slices the weights but leaves the hidden biases whole."""
    return W1[keep1], b1, W2[keep2][:, keep1], b2, W3[:, keep2], b3


def slice_drops_the_biases(W1, b1, W2, b2, W3, b3, keep1, keep2):
    """Builds the ticket with zero biases."""
    return (
        W1[keep1],
        torch.zeros(len(keep1)),
        W2[keep2][:, keep1],
        torch.zeros(len(keep2)),
        W3[:, keep2],
        torch.zeros_like(b3),
    )


MUTANTS = {
    "check_per_round_fraction": [fraction_exponent_R, fraction_linear, fraction_survivors, fraction_root_of_zeta],
    "check_row_scores": [scores_over_columns, scores_without_bias, scores_squared, scores_bias_added, scores_l1],
    "check_prune_mask": [
        mask_floor,
        mask_count_from_all_units,
        mask_prunes_highest,
        mask_ignores_dead_rows,
        mask_removes_the_last_unit,
    ],
    "check_slice_ticket": [
        slice_rows_only,
        slice_next_layer_rows,
        slice_swapped,
        slice_forgets_the_bias,
        slice_drops_the_biases,
    ],
}
