"""Fitting a wire fit request in this process (the planner's IK for each observed handover, then
`service.core.fit`), and its admission: every observation is sized as an evaluation of one candidate."""

from __future__ import annotations

import time

import torch

from kinematics.human import HumanArm
from service.core.costs import PAPER_SCALE
from service.core.fit import FREE_PARAMETERS, Fit, Observations, PersonModel, Prior, fit, offered, stack
from service.core.problem import check_deadline
from service.runtime.admission import ONE_POSE, admit
from service.runtime.errors import RequestError
from service.runtime.poses import pose_to_matrix
from service.runtime.problems import build_problem, person
from service.runtime.settings import LimitSettings
from service.wire import PersonSpec, ProblemSpec
from service.wire.fit import FitRequest, FitResponse, ObservedHandover
from service.wire.fit import PersonModel as WirePersonModel


def observation_spec(request: FitRequest, observation: ObservedHandover) -> ProblemSpec:
    """The planning problem of one observed handover (its object and person, the request's discretisation)."""
    return ProblemSpec(
        object=observation.object,
        person=observation.person,
        human_resolution=request.human_resolution,
        swivel_samples=request.swivel_samples,
        clearance=request.clearance,
    )


def at_observation(index: int, error: RequestError) -> RequestError:
    return RequestError(("observations", index, *error.location), f"observations[{index}]: {error.message}", error.kind)


def admit_fit(request: FitRequest, limits: LimitSettings) -> None:
    """RequestError naming the observation of an unknown object; LimitError for an observation over the limits."""
    for i, observation in enumerate(request.observations):
        try:
            admit(observation_spec(request, observation), ONE_POSE, limits)
        except RequestError as error:
            raise at_observation(i, error) from error


def arm_of(request: FitRequest) -> HumanArm:
    """The person's arm model (its nominal cost, its joint limits), of the first observation's person."""
    return person(request.observations[0].person if request.observations else PersonSpec()).arm


def prior(request: FitRequest) -> Prior:
    arm = arm_of(request)
    spec = request.prior
    weights = torch.tensor(spec.weights, dtype=torch.float64) if spec.weights is not None else arm.weights
    rest = torch.tensor(spec.rest, dtype=torch.float64) if spec.rest is not None else arm.rest
    return Prior(PersonModel(spec.rationality, weights, rest), spec.rationality_sd, spec.weights_sd, spec.rest_sd)


def observe(request: FitRequest, deadline: float | None = None) -> Observations:
    """The observations as the fit takes them; RequestError naming the observation whose grasp the object lacks,
    whose offered candidate leaves the person no configuration with it, or whose joint angles the arm cannot take."""
    offers, taken, joints = [], [], []
    for i, observation in enumerate(request.observations):
        check_deadline(deadline, "solving the observations' IK")
        try:
            problem = build_problem(observation_spec(request, observation))
        except RequestError as error:
            raise at_observation(i, error) from error
        world_T_object, object_T_tool = (
            pose_to_matrix(observation.world_T_object),
            pose_to_matrix(observation.object_T_tool),
        )
        offer = offered(problem, world_T_object[None], object_T_tool[None])[0]
        grasp = ("observations", i, "grasp")
        if observation.grasp not in offer.names:
            raise RequestError(
                grasp,
                f"observations[{i}]: object {problem.obj.name!r} has no human grasp {observation.grasp!r}; its human "
                f"grasps: {list(offer.names)}",
            )
        mask = offer.taken(observation.grasp)
        if not mask.any():
            raise RequestError(
                grasp,
                f"observations[{i}]: the offered candidate leaves the person no configuration with grasp "
                f"{observation.grasp!r} (its robot grasp blocks it or the person cannot reach it): the observed "
                "choice is impossible under the model",
                "infeasible_observation",
            )
        q = None
        if observation.q is not None:
            q = torch.tensor(observation.q, dtype=torch.float64)
            if not bool(problem.person.arm.within_limits(q)):
                raise RequestError(
                    ("observations", i, "q"),
                    f"observations[{i}]: the joint angles lie outside the arm model's joint limits",
                    "infeasible_observation",
                )
        offers.append(offer.q)
        taken.append(mask)
        joints.append(q)
    return stack(offers, taken, joints)


def wire_model(model: PersonModel) -> WirePersonModel:
    return WirePersonModel(
        rationality=float(model.rationality), weights=model.weights.tolist(), rest=model.rest.tolist()
    )


def fit_response(result: Fit, warnings: list[str], timings: dict[str, float]) -> FitResponse:
    return FitResponse(
        model=wire_model(result.model),
        standard_errors=wire_model(result.standard_errors),
        log_likelihood=result.log_likelihood,
        log_posterior=result.log_posterior,
        observations=result.observations,
        converged=result.converged,
        warnings=warnings,
        timings_s=timings,
    )


def run_fit(request: FitRequest, deadline: float | None = None) -> FitResponse:
    """Fit a request; `deadline` as in `service.runtime.planning.run_plan`."""
    start = time.perf_counter()
    data = observe(request, deadline)
    timings = {"ik": time.perf_counter() - start}
    mark = time.perf_counter()
    warnings = []
    n = len(data)
    if n < request.min_observations:
        warnings.append(f"{n} observation(s), fewer than min_observations ({request.min_observations}): the prior")
        data = stack([], [], [])
    check_deadline(deadline, "fitting")
    result = fit(data, prior(request), arm_of(request).joint_limits.to(torch.float64), PAPER_SCALE)
    timings["fit"] = time.perf_counter() - mark
    if not result.converged:
        warnings.append(f"the optimiser did not converge: {result.message}")
    if result.hessian_regularised:
        warnings.append("the Hessian was not positive definite at the optimum: standard errors are regularised")
    if 0 < len(data) < FREE_PARAMETERS:
        warnings.append(f"{len(data)} observation(s) for {FREE_PARAMETERS} free parameters: the prior shapes the fit")
    timings["total"] = time.perf_counter() - start
    return fit_response(result, warnings, timings)
