"""The viewer: a viser server whose GUI chooses the object, goal, metric, plan rank and the person's grasp, and
whose scene shows that plan (`PlanDrawing`), or the best plan of each metric side by side."""

from __future__ import annotations

import threading
import time
import webbrowser
from collections.abc import Callable
from typing import get_args

import numpy as np
import viser
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from service.errors import HandoverError
from service.studies.drawing import draw_histogram
from service.viewer.drawing import PlanDrawing
from service.viewer.scene import person_choice
from service.viewer.sources import PlanSource
from service.wire import EvaluateRequest, EvaluateResponse, Metric, Plan, PlanRequest, PlanResponse, Pose, Shape

NO_GOAL = "(no goal)"
METRICS: tuple[str, ...] = get_args(Metric)
COMPARE_SPACING = 2.2  # metres between the side-by-side scenes (along y)


def histogram_image(plan: Plan) -> np.ndarray:
    """The plan's cost histogram with its great / OK / bad regions, as an RGB image [H, W, 3]."""
    figure = Figure(figsize=(4.2, 2.6), dpi=100)
    draw_histogram(figure.add_subplot(), plan.histogram, f"plan {plan.rank}: E[total] = {plan.expected_total_cost:.3f}")
    figure.tight_layout()
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def plan_summary(response: PlanResponse, plan: Plan | None, grasp: int) -> str:
    """Markdown: the plan's robot grasp, scores, the chosen human grasp and the closest robot-person pair."""
    if plan is None:
        return f"**No plan**: {response.reason or 'none found'}"
    choice = plan.grasp_distribution[grasp]
    goal = "" if choice.expected_goal_cost is None else f", at the goal {choice.expected_goal_cost:.3f}"
    return (
        f"**Plan {plan.rank}** of {len(response.plans)} by {response.metric} cost · "
        f"robot grasp `{plan.robot_grasp}`\n\n"
        f"feasibility {plan.scores.feasibility:g} · average {plan.scores.average_cost:.3f} · "
        f"expected {plan.scores.expected_cost:.3f} · E[total] {plan.expected_total_cost:.3f}\n\n"
        f"Person's grasp {grasp + 1} of {len(plan.grasp_distribution)}: `{choice.grasp}` #{choice.grasp_index}, "
        f"P = {choice.probability:.2f}, {choice.configurations} configurations, expected cost "
        f"{choice.expected_handover_cost:.3f}{goal}{' (regrasp)' if choice.regrasp else ''}"
        f"{closest_summary(plan)}"
    )


def closest_summary(plan: Plan) -> str:
    """Markdown: the plan's closest robot-person pair and its gap, with the body clearance; empty if none."""
    if plan.closest is None:
        return ""
    pair = plan.closest
    clearance = "" if plan.body_clearance is None else f" (body clearance {plan.body_clearance:g} m)"
    return f"\n\nClosest to the person: `{pair.robot_link}` and `{pair.person_link}`, {pair.distance:.3f} m{clearance}"


class Viewer:
    """Plans from `source` for requests like `base` (object, goals and metric set by the GUI) and shows them."""

    def __init__(self, source: PlanSource, base: PlanRequest, host: str = "127.0.0.1", port: int = 8080):
        self.source = source
        self.base = base
        self.lock = threading.RLock()
        self.plans: dict[str, PlanResponse] = {}
        self.evaluations: dict[str, EvaluateResponse] = {}
        self.objects = {summary.name: summary for summary in source.objects()}
        if not isinstance(base.object, str):
            raise ValueError("object: the viewer shows built-in objects (see `handover objects`)")
        goals = self._goal_options(base.object)
        goal = base.goals[0] if base.goals else NO_GOAL
        if len(base.goals) > 1 or not isinstance(goal, str) or goal not in goals:
            raise ValueError(f"goal: expected one goal of {base.object!r} ({list(goals[1:])}), got {base.goals}")
        self.urdfs = (source.human_urdf(base.person), source.pr2_urdf(base.robot))
        self.server = viser.ViserServer(host=host, port=port, label="Handover planner", verbose=False)
        self.server.scene.set_up_direction("+z")
        self.server.initial_camera.position = (1.25, -2.3, 1.75)
        self.server.initial_camera.look_at = (0.5, 0.05, 1.0)
        self.server.scene.add_grid("/floor", width=6.0, height=8.0, cell_size=0.25, position=(0.5, 0.0, 0.0))
        self.drawing = PlanDrawing(self.server, "/plan", base.person, base.robot, *self.urdfs)
        self.comparison: dict[str, PlanDrawing] = {}  # drawn the first time the metrics are compared
        gui = self.server.gui
        self.object = gui.add_dropdown("object", tuple(self.objects), initial_value=base.object)
        self.goal = gui.add_dropdown("goal", goals, initial_value=goal)
        self.metric = gui.add_dropdown("metric", METRICS, initial_value=base.metric)
        self.rank = gui.add_slider("plan rank", min=1, max=max(base.top_k, 2), step=1, initial_value=1)
        self.grasp = gui.add_slider("person's grasp", min=1, max=2, step=1, initial_value=1)
        self.compare = gui.add_checkbox("compare the metrics", initial_value=False)
        self.capsules = gui.add_checkbox("collision capsules", initial_value=True)
        self.summary = gui.add_markdown("")
        self.histogram = gui.add_image(np.full((260, 420, 3), 255, dtype=np.uint8), label="cost histogram")
        self.object.on_update(lambda _: self._reporting(self._object_changed))
        self.capsules.on_update(lambda _: self._show_capsules())
        for control in (self.goal, self.metric, self.rank, self.grasp, self.compare):
            control.on_update(lambda _: self._reporting(self.refresh))
        try:
            self.refresh()
        except BaseException:
            self.server.stop()
            raise

    def _show_capsules(self) -> None:
        """Show or hide the collision capsules of every drawing, as the checkbox says."""
        with self.lock:
            for drawing in (self.drawing, *self.comparison.values()):
                drawing.capsules_visible = self.capsules.value

    def _reporting(self, update: Callable[[], None]) -> None:
        """Run a GUI update; a planning error shows in the panel instead of the plan."""
        try:
            update()
        except (HandoverError, ValueError) as error:
            self.summary.content = f"**Error**: {error}"

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def _goal_options(self, name: str) -> tuple[str, ...]:
        if name not in self.objects:
            raise ValueError(f"object: unknown object {name!r}; known: {sorted(self.objects)}")
        return (NO_GOAL, *self.objects[name].goals)

    def _object_changed(self) -> None:
        with self.lock:
            self.goal.options = self._goal_options(self.object.value)  # resets the goal to the first option
            self.refresh()

    def request(self, metric: str) -> PlanRequest:
        """The request of the GUI's object and goal, ranked by `metric`."""
        goals = [] if self.goal.value == NO_GOAL else [self.goal.value]
        return self.base.model_copy(update={"object": self.object.value, "goals": goals, "metric": metric})

    def plan(self, request: PlanRequest) -> PlanResponse:
        key = request.model_dump_json()
        if key not in self.plans:
            self.plans[key] = self.source.plan(request)
        return self.plans[key]

    def evaluate(self, request: PlanRequest, plan: Plan) -> EvaluateResponse:
        """Every configuration of one plan (its candidate evaluated in full)."""
        fields = request.model_dump(exclude={"metric", "region", "top_k"})
        evaluation = EvaluateRequest.model_validate(
            {
                **fields,
                "world_T_object": plan.world_T_object.model_dump(),
                "object_T_tool": plan.object_T_tool.model_dump(),
            }
        )
        key = evaluation.model_dump_json()
        if key not in self.evaluations:
            self.evaluations[key] = self.source.evaluate(evaluation)
        return self.evaluations[key]

    def goal_pose(self) -> Pose | None:
        if self.goal.value == NO_GOAL:
            return None
        spec = self.source.object_spec(self.object.value)
        return next(g.pose for g in [*spec.goals, *spec.user_study_goals] if g.name == self.goal.value)

    def refresh(self) -> None:
        """Plan what the GUI asks for (cached) and redraw."""
        with self.lock:
            self.summary.content = "*planning…*"
            shapes = self.source.object_spec(self.object.value).shapes
            goal = self.goal_pose()
            comparing = self.compare.value
            self.drawing.visible = not comparing
            if comparing and not self.comparison:
                self.comparison = {
                    metric: PlanDrawing(
                        self.server,
                        f"/compare/{metric}",
                        self.base.person,
                        self.base.robot,
                        *self.urdfs,
                        offset=(0.0, (i - 1) * COMPARE_SPACING, 0.0),
                        title=f"best by {metric} cost",
                    )
                    for i, metric in enumerate(METRICS)
                }
                self._show_capsules()
            for metric, drawing in self.comparison.items():
                drawing.visible = comparing
                if comparing:
                    self._draw(drawing, self.request(metric), shapes, goal, rank=1, grasp=0)
            request = self.request(self.metric.value)
            response = self.plan(request)
            self.rank.max = max(len(response.plans), 2)
            self.rank.disabled = len(response.plans) < 2
            plan = response.plans[min(self.rank.value, len(response.plans)) - 1] if response.plans else None
            grasp = 0
            self.histogram.visible = plan is not None
            if plan is None:
                self.drawing.visible = False
            else:
                self.grasp.max = max(len(plan.grasp_distribution), 2)
                self.grasp.disabled = len(plan.grasp_distribution) < 2
                grasp = min(self.grasp.value, len(plan.grasp_distribution)) - 1
                if not comparing:
                    self._draw(self.drawing, request, shapes, goal, self.rank.value, grasp)
                self.histogram.image = histogram_image(plan)
            self.summary.content = plan_summary(response, plan, grasp)

    def _draw(
        self, drawing: PlanDrawing, request: PlanRequest, shapes: list[Shape], goal: Pose | None, rank: int, grasp: int
    ) -> None:
        """Draw the `rank`-th plan of `request` (the last if fewer), the person in its `grasp`-th likeliest grasp."""
        response = self.plan(request)
        if not response.plans:
            drawing.visible = False
            return
        plan = response.plans[min(rank, len(response.plans)) - 1]
        evaluation = self.evaluate(request, plan)
        choice = person_choice(plan, evaluation if goal is not None else None, grasp)
        drawing.set_object(shapes)
        drawing.show(plan, choice.handover_q, goal, choice.goal_q, evaluation.handover_configurations)

    def serve_forever(self, open_browser: bool = False) -> None:
        """Block until interrupted; with `open_browser`, open the viewer in the default browser first."""
        if open_browser:
            webbrowser.open(self.url)
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
        finally:
            self.server.stop()
