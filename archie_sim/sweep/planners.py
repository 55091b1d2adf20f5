"""The planner configs of a sweep: names (and budgets) resolved to `PlannerRef`s, and the
seeds they use (for provenance)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from archie_sim.errors import ArchieError, PlannerError
from archie_sim.sweep.worker import PlannerRef
from planner import registry

__all__ = ["parse_budgets", "planner_seeds", "resolve_planners"]


def resolve_planners(names: Sequence[str] | None, budgets: Sequence[float] = ()) -> list[PlannerRef]:
    """Planner config texts (default: every available planner) -> refs, with every planner
    that has a ``time_limit`` parameter expanded into one config per budget (seconds)."""
    texts = list(names) if names else registry.available()
    if not texts:
        raise PlannerError("--planners: no planner is available")
    refs: list[PlannerRef] = []
    for text in texts:
        config = registry.parse_config(text)
        spec = registry.get_spec(config.name)
        if not spec.installed():
            config.make()  # raises PlannerError with the install hint
        configs = [config]
        if budgets:
            try:
                has_budget = "time_limit" in registry.parameters(config.name)
            except ImportError as exc:
                raise PlannerError(f"planner '{config.name}' cannot be loaded: {exc}") from None
            if has_budget:
                configs = [config.with_params(time_limit=float(b)) for b in budgets]
        for c in configs:
            ref = PlannerRef(c.name, spec.target, c.params, c.label)
            if ref.label not in (r.label for r in refs):
                refs.append(ref)
    return refs


def parse_budgets(text: str | None) -> list[float]:
    if not text:
        return []
    try:
        budgets = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise ArchieError(f"--budgets: expected seconds separated by commas, got {text!r}") from None
    if not budgets or any(not (b > 0) for b in budgets):
        raise ArchieError(f"--budgets: every budget must be a positive number of seconds, got {text!r}")
    return budgets


def planner_seeds(refs: Iterable[PlannerRef]) -> dict[str, object]:
    seeds = {}
    for ref in refs:
        try:
            defaults = registry.parameters(ref.name)
        except Exception:  # noqa: BLE001 - provenance must not stop a sweep
            defaults = {}
        params = {**defaults, **dict(ref.params)}
        found = {k: v for k, v in params.items() if "seed" in k}
        if found:
            seeds[ref.label] = found
    return seeds
