"""The person-model fit: recovery within the reported uncertainty on data simulated from known parameters (a
coverage check), the prior for no data, the likelihood against a brute-force sum, and plans for the fitted model
against plans for the nominal one, for the simulated person."""

from __future__ import annotations

import math

import pytest
import torch

from service.core.costs import PAPER_SCALE
from service.core.fit import Observations, PersonModel, Prior, draw_choices, fit, log_likelihoods, offered, stack
from service.core.planner import discretise_grasps
from service.runtime.problems import build_problem, region
from service.wire import PlanRequest

COARSE = {"object": "mug", "human_resolution": {"metres": 0.05, "radians": 0.8}, "swivel_samples": 8}
SPREADS = (0.5, 0.3, 0.15)  # of log lambda, log w, q* (radians): the prior the people are drawn from


@pytest.fixture(scope="module")
def offers():
    """40 candidates with at least two grasp TSRs available, drawn from the default region's grid."""
    request = PlanRequest.model_validate(COARSE)
    problem = build_problem(request)
    grasps = discretise_grasps(problem)
    poses = region(request.region).poses(problem.person)
    generator = torch.Generator().manual_seed(1)
    p = torch.randint(poses.shape[0], (200,), generator=generator)
    r = torch.randint(len(grasps.robot), (200,), generator=generator)
    candidates = offered(problem, poses[p], grasps.robot.object_T_grasp[r])
    found = [offer for offer in candidates if offer.tsr_index.unique().numel() > 1][:40]
    assert len(found) == 40
    return problem, found


def nominal(problem) -> PersonModel:
    return PersonModel(10.0, problem.person.arm.weights, problem.person.arm.rest)


def prior_and_limits(problem) -> tuple[Prior, torch.Tensor]:
    """The nominal prior of the tests' spreads, and the person's joint limits in float64."""
    return Prior(nominal(problem), *SPREADS), problem.person.arm.joint_limits.to(torch.float64)


def draw_person(prior: Prior, generator: torch.Generator) -> PersonModel:
    """A person drawn from the prior (weights renormalised to the prior's sum, as the fit identifies them)."""
    n = prior.nominal
    z = torch.randn(15, generator=generator, dtype=torch.float64)
    lam = n.rationality * math.exp(prior.rationality_sd * float(z[0]))
    weights = n.weights * (prior.weights_sd * z[1:8]).exp()
    rest = n.rest + prior.rest_sd * z[8:]
    return PersonModel(lam, weights * (n.weights.sum() / weights.sum()), rest)


def observe(offers, person: PersonModel, joints: bool, generator: torch.Generator) -> Observations:
    nothing = [torch.zeros(o.q.shape[0], dtype=torch.bool) for o in offers]
    blank = stack([o.q for o in offers], nothing, [None] * len(offers))
    chosen = draw_choices(blank, person, PAPER_SCALE, generator).tolist()
    return stack(
        [o.q for o in offers],
        [o.tsr_index == o.tsr_index[i] for o, i in zip(offers, chosen, strict=True)],
        [o.q[i] if joints else None for o, i in zip(offers, chosen, strict=True)],
    )


def test_95_percent_intervals_cover_the_true_parameters_in_at_least_80_percent_of_20_people(offers):
    """People drawn from the prior, 40 observed handovers each with joint angles: each fitted number's 95 %
    interval (estimate +- 1.96 standard errors) covers the true value in at least 80 % of the 20 people, for
    lambda, and over all 15 numbers together."""
    problem, found = offers
    prior, limits = prior_and_limits(problem)
    generator = torch.Generator().manual_seed(7)
    covered = []
    for _ in range(20):
        person = draw_person(prior, generator)
        result = fit(observe(found, person, True, generator), prior, limits, PAPER_SCALE)
        truth = torch.cat([torch.tensor([person.rationality]), person.weights, person.rest])
        estimate = torch.cat([torch.tensor([result.model.rationality]), result.model.weights, result.model.rest])
        spread = result.standard_errors
        error = torch.cat([torch.tensor([spread.rationality]), spread.weights, spread.rest])
        covered.append((estimate - truth).abs() <= 1.96 * error)
    coverage = torch.stack(covered).double()
    assert coverage[:, 0].mean() >= 0.8
    assert coverage.mean() >= 0.8


def test_observed_joint_angles_bring_the_rest_configuration_closer_than_the_prior(offers):
    """For each of 3 people drawn from the prior, 40 handovers with joint angles: the fitted q* is nearer the
    person's than the prior's q* is."""
    problem, found = offers
    prior, limits = prior_and_limits(problem)
    generator = torch.Generator().manual_seed(3)
    gains = []
    for _ in range(3):
        person = draw_person(prior, generator)
        data = observe(found, person, True, generator)
        result = fit(data, prior, limits, PAPER_SCALE)
        before = (prior.nominal.rest - person.rest).norm()
        after = (result.model.rest - person.rest).norm()
        gains.append(float(before - after))
    assert all(g > 0 for g in gains)


def test_no_observations_give_the_prior_and_its_spread(offers):
    problem, _ = offers
    prior, limits = prior_and_limits(problem)
    result = fit(stack([], [], []), prior, limits, PAPER_SCALE)
    assert result.observations == 0 and result.log_likelihood == 0.0
    assert result.model.rationality == pytest.approx(10.0)
    torch.testing.assert_close(result.model.weights, prior.nominal.weights)
    torch.testing.assert_close(result.model.rest, prior.nominal.rest)
    torch.testing.assert_close(result.standard_errors.rest, torch.full((7,), SPREADS[2], dtype=torch.float64))
    assert result.standard_errors.rationality == pytest.approx(10.0 * SPREADS[0], rel=1e-6)


def test_the_likelihood_is_the_brute_force_sum_of_eq_2(offers):
    """log P of a grasp TSR and of a configuration, against explicit sums over the offered configurations."""
    problem, found = offers
    person = PersonModel(4.0, problem.person.arm.weights * 1.3, problem.person.arm.rest + 0.1)
    offer = found[0]
    k = int(offer.tsr_index[0])
    data = stack([offer.q, offer.q], [offer.tsr_index == k] * 2, [None, offer.q[0]])
    got = log_likelihoods(data, person, PAPER_SCALE)
    w, rest = person.weights.tolist(), person.rest.tolist()
    costs = [
        PAPER_SCALE * math.sqrt(sum(wi * (a - r) ** 2 for wi, a, r in zip(w, q, rest, strict=True)))
        for q in offer.q.tolist()
    ]
    weights = [math.exp(-4.0 * c) for c in costs]
    grasp = sum(w for w, t in zip(weights, (offer.tsr_index == k).tolist(), strict=True) if t) / sum(weights)
    assert float(got[0]) == pytest.approx(math.log(grasp), rel=1e-6)
    assert float(got[1]) == pytest.approx(math.log(weights[0] / sum(weights)), rel=1e-6)
