"""A person's choice model fitted to the handovers they took: rationality lambda, cost weights w and rest
configuration q*, by maximum a posteriori under the planner's Boltzmann model, with the nominal model as the prior.

An observation is one offered candidate: every configuration the robot's grasp leaves the person at the handover
(the IK solutions of every free human grasp, `offered`) and what the person did: the grasp TSR they took, whose
likelihood is eq. 2 marginalised over that TSR's grasps and their configurations,
`P(t) = sum_{q in Q_t} exp(-lam C(q)) / sum_{q in Q} exp(-lam C(q))`, or, where a tracker gave them, their arm's
joint angles q_o, chosen among the offered configurations and itself (if it is not one of them):
`P(q_o) = exp(-lam C(q_o)) / sum_{q in Q + {q_o}} exp(-lam C(q))`.

Identifiability: `lam C(q) = lam s sqrt(sum w (q - q*)^2)` is unchanged by `w -> c^2 w, lam -> lam / c`, so w is
fitted with its sum fixed to the prior's: lambda, the ratios of w and q* are the parameters. Grasp choices alone
inform all of them only weakly (a choice between TSRs is a few bits, and many (lam, w, q*) rank the TSRs alike);
joint angles inform q* and w directly (each observed configuration pulls q* towards it). The prior (log-normal on
lambda and w, normal on q*, centred on the nominal model) keeps few observations from overfitting and sets the
uncertainty of what the data do not inform.

The optimiser is SciPy's L-BFGS-B, within bounds, on torch autograd gradients; the standard errors come from the
Laplace approximation: the inverse Hessian of the negative log posterior at the optimum, carried to (lambda, w,
q*) by the delta method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from scipy.optimize import minimize
from torch.nn.utils.rnn import pad_sequence

from service.core.conflicts import free_grasps
from service.core.grasps import discretise
from service.core.metrics import DTYPE
from service.core.problem import Problem, per_chunk, solve_person

RATIONALITY_BOUNDS = (1e-2, 1000.0)  # within the wire's bounds on a plan's rationality and cost weights
WEIGHT_BOUNDS = (1e-3, 1000.0)
FREE_PARAMETERS = 14  # lambda, 6 weight ratios, 7 rest angles
EPS = 1e-12  # inside the cost's square root: its gradient is finite at q = q*; changes costs by < 1e-5


@dataclass(frozen=True)
class PersonModel:
    """The choice model of one person: lambda (a 0-d tensor while fitting), the cost weights w [7] and the rest
    configuration q* [7]."""

    rationality: float | torch.Tensor
    weights: torch.Tensor
    rest: torch.Tensor


@dataclass(frozen=True)
class Prior:
    """The nominal model and the prior's spreads: of log lambda, of log w, and of q* (radians)."""

    nominal: PersonModel
    rationality_sd: float
    weights_sd: float
    rest_sd: float


@dataclass(frozen=True)
class Observations:
    """B observed handovers, padded to M offered configurations each: `q` [B, M, 7], `offered` [B, M], `taken`
    [B, M] (the configurations of the grasp TSR taken), `joints` [B, 7] the observed configuration where
    `has_joints` [B]."""

    q: torch.Tensor
    offered: torch.Tensor
    taken: torch.Tensor
    joints: torch.Tensor
    has_joints: torch.Tensor

    def __len__(self) -> int:
        return self.q.shape[0]


def stack(offered: list[torch.Tensor], taken: list[torch.Tensor], joints: list[torch.Tensor | None]) -> Observations:
    """Observations from each handover's offered configurations [M_i, 7], the taken mask [M_i] and the observed
    joint angles [7] (or None)."""
    if not offered:
        empty = torch.zeros(0, 0, dtype=torch.bool)
        return Observations(
            torch.zeros(0, 0, 7, dtype=DTYPE),
            empty,
            empty,
            torch.zeros(0, 7, dtype=DTYPE),
            torch.zeros(0, dtype=torch.bool),
        )
    q = pad_sequence([t.to(DTYPE) for t in offered], batch_first=True)
    present = pad_sequence([torch.ones(t.shape[0], dtype=torch.bool) for t in offered], batch_first=True)
    return Observations(
        q=q,
        offered=present,
        taken=pad_sequence(taken, batch_first=True),
        joints=torch.stack([torch.zeros(7, dtype=DTYPE) if j is None else j.to(DTYPE) for j in joints]),
        has_joints=torch.tensor([j is not None for j in joints], dtype=torch.bool),
    )


def cost(q: torch.Tensor, weights: torch.Tensor, rest: torch.Tensor, scale: float) -> torch.Tensor:
    """The planner's weighted distance `s sqrt(sum w (q - q*)^2)`, differentiable at q = q*."""
    return scale * (((q - rest).square() * weights).sum(-1) + EPS).sqrt()


def log_likelihoods(data: Observations, model: PersonModel, scale: float) -> torch.Tensor:
    """log P of each observation [B] under `model` (differentiable in its tensors)."""
    lam = model.rationality
    logits = -lam * cost(data.q, model.weights, model.rest, scale)
    everything = torch.logsumexp(torch.where(data.offered, logits, -torch.inf), -1)
    grasp = torch.logsumexp(torch.where(data.taken, logits, -torch.inf), -1) - everything
    joints = -lam * cost(data.joints, model.weights, model.rest, scale)
    offered = (data.offered & (data.q == data.joints[:, None]).all(-1)).any(-1)  # q_o is one of Q
    configuration = joints - torch.where(offered, everything, torch.logaddexp(everything, joints))
    return torch.where(data.has_joints, configuration, grasp)


def choice_probabilities(data: Observations, model: PersonModel, scale: float) -> torch.Tensor:
    """P(q) [B, M] over each observation's offered configurations (eq. 2)."""
    logits = -model.rationality * cost(data.q, model.weights, model.rest, scale)
    return torch.softmax(torch.where(data.offered, logits, -torch.inf), -1)


@dataclass(frozen=True)
class Fit:
    """The MAP model, its standard errors (the same shapes), the log-likelihood and log posterior at the optimum,
    the observations used, and how the optimiser ended."""

    model: PersonModel
    standard_errors: PersonModel
    log_likelihood: float
    log_posterior: float
    observations: int
    converged: bool
    message: str
    hessian_regularised: bool


class Parameters:
    """The optimiser's vector x [15]: log lambda, log w (up to a common factor: w keeps the prior's sum), q*."""

    def __init__(self, prior: Prior, joint_limits: torch.Tensor):
        self.prior = prior
        self.total = float(prior.nominal.weights.sum())
        low = [math.log(RATIONALITY_BOUNDS[0])] + [math.log(WEIGHT_BOUNDS[0])] * 7 + joint_limits[:, 0].tolist()
        high = [math.log(RATIONALITY_BOUNDS[1])] + [math.log(WEIGHT_BOUNDS[1])] * 7 + joint_limits[:, 1].tolist()
        self.bounds = list(zip(low, high, strict=True))

    def start(self) -> torch.Tensor:
        nominal = self.prior.nominal
        x = torch.cat(
            [
                torch.tensor([math.log(nominal.rationality)], dtype=DTYPE),
                nominal.weights.to(DTYPE).clamp_min(WEIGHT_BOUNDS[0]).log(),
                nominal.rest.to(DTYPE),
            ]
        )
        low, high = (torch.tensor(b, dtype=DTYPE) for b in zip(*self.bounds, strict=True))
        return torch.minimum(torch.maximum(x, low), high)

    def model(self, x: torch.Tensor) -> PersonModel:
        raw = x[1:8].exp()
        return PersonModel(x[0].exp(), raw * (self.total / raw.sum()), x[8:15])

    def flat(self, x: torch.Tensor) -> torch.Tensor:
        """(lambda, w, q*) [15] of x, for the delta method."""
        model = self.model(x)
        return torch.cat([torch.as_tensor(model.rationality)[None], model.weights, model.rest])

    def log_prior(self, x: torch.Tensor) -> torch.Tensor:
        prior, nominal = self.prior, self.prior.nominal
        log_lam = x[0] - math.log(nominal.rationality)
        log_w = x[1:8] - nominal.weights.to(DTYPE).clamp_min(WEIGHT_BOUNDS[0]).log()
        rest = x[8:15] - nominal.rest.to(DTYPE)
        return -0.5 * (
            (log_lam / prior.rationality_sd).square()
            + (log_w / prior.weights_sd).square().sum()
            + (rest / prior.rest_sd).square().sum()
        )


def fit(data: Observations, prior: Prior, joint_limits: torch.Tensor, scale: float) -> Fit:
    """The MAP model of the observations (the prior's mode and spread for none) and its Laplace standard errors;
    `joint_limits` [7, 2] bound q*, `scale` is the cost's scale s."""
    parameters = Parameters(prior, joint_limits)

    def negative_log_posterior(x: torch.Tensor) -> torch.Tensor:
        total = -parameters.log_prior(x)
        if len(data):
            total = total - log_likelihoods(data, parameters.model(x), scale).sum()
        return total

    def objective(values: np.ndarray) -> tuple[float, np.ndarray]:
        x = torch.tensor(values, dtype=DTYPE, requires_grad=True)
        value = negative_log_posterior(x)
        (gradient,) = torch.autograd.grad(value, x)
        return float(value.detach()), gradient.numpy()

    result = minimize(objective, parameters.start().numpy(), jac=True, method="L-BFGS-B", bounds=parameters.bounds)
    x = torch.tensor(result.x, dtype=DTYPE)
    hessian = torch.autograd.functional.hessian(negative_log_posterior, x)
    eigenvalues, vectors = torch.linalg.eigh(0.5 * (hessian + hessian.T))
    floor = 1e-9 * float(eigenvalues.abs().max())
    regularised = bool((eigenvalues < floor).any())
    covariance = vectors @ torch.diag(1.0 / eigenvalues.clamp_min(floor)) @ vectors.T
    jacobian = torch.autograd.functional.jacobian(parameters.flat, x)
    errors = (jacobian @ covariance @ jacobian.T).diagonal().clamp_min(0).sqrt()
    model = parameters.model(x)
    log_likelihood = float(log_likelihoods(data, model, scale).sum()) if len(data) else 0.0
    return Fit(
        model=PersonModel(float(model.rationality), model.weights.detach(), model.rest.detach()),
        standard_errors=PersonModel(float(errors[0]), errors[1:8], errors[8:15]),
        log_likelihood=log_likelihood,
        log_posterior=-float(result.fun),
        observations=len(data),
        converged=bool(result.success),
        message=str(result.message),
        hessian_regularised=regularised,
    )


def draw_choices(data: Observations, model: PersonModel, scale: float, generator: torch.Generator) -> torch.Tensor:
    """A configuration index [B] drawn from each observation's choice distribution P(q) (simulated people)."""
    return torch.multinomial(choice_probabilities(data, model, scale), 1, generator=generator)[:, 0]


def offered(problem: Problem, world_T_object: torch.Tensor, object_T_tool: torch.Tensor) -> list[Offer]:
    """Every configuration each candidate (the object at `world_T_object` [B, 4, 4], held at `object_T_tool`
    [B, 4, 4]) leaves the person at the handover: the IK solutions of the human grasps its robot grasp leaves
    free. Human IK in chunks of candidates, as the planner's."""
    human = discretise(problem.obj.human_tsrs, problem.human_resolution)
    free = free_grasps(human.object_T_grasp, object_T_tool, problem.person.arm.hand, problem.clearance).T  # [B, K]
    found = []
    step = per_chunk(len(human) * problem.solutions_per_target)
    for start in range(0, world_T_object.shape[0], step):
        rows = slice(start, start + step)
        hand = solve_person(problem, world_T_object[rows], human.object_T_grasp)
        valid = hand.valid & free[rows, :, None]
        for q, available in zip(hand.q, valid, strict=True):  # one offer each: they differ in size
            k, n = available.nonzero(as_tuple=True)
            found.append(Offer(q[k, n].to(DTYPE), human.tsr_index[k], human.names))
    return found


@dataclass(frozen=True)
class Offer:
    """The configurations `q` [M, 7] a candidate offers the person, the grasp TSR of each (`tsr_index` [M], into
    `names`)."""

    q: torch.Tensor
    tsr_index: torch.Tensor
    names: tuple[str, ...]

    def taken(self, grasp: str) -> torch.Tensor:
        """[M]: the configurations of the grasp TSR named `grasp` (none for a name the object lacks)."""
        if grasp not in self.names:
            return torch.zeros_like(self.tsr_index, dtype=torch.bool)
        return self.tsr_index == self.names.index(grasp)
