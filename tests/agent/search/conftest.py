"""Shared fixtures of the search tests: the hand-made home's scripted VLM scores."""

from tests.mocks.trees import home_tree

from heven.agent.runtime.effects import Ask

# Scores by node of `home_tree()`, and by the candidate text the VLM sees for it (normalised
# over the offered candidates by the ScriptedVLM). A room's or area's text is its caption with
# the objects below it, e.g. "lounge with cushion, remote control".
NODE_SCORES = {
    "room:b": 0.5,
    "room:l": 0.3,
    "room:k": 0.2,
    "area:b.1": 0.6,
    "area:b.2": 0.4,
    "area:l.1": 1.0,
    "area:k.1": 1.0,
    "pillar:1": 0.6,
    "pillar:2": 0.3,
    "pillar:3": 0.1,
    "pillar:4": 0.6,
    "pillar:5": 0.4,
    "pillar:6": 0.55,
    "pillar:7": 0.45,
    "pillar:8": 1.0,
}


def scores_for(tree) -> dict[str, float]:
    """NODE_SCORES keyed by the texts of the nodes of `tree` (a part of `home_tree()`)."""
    return {tree.describe(node): NODE_SCORES[node] for node in tree.nodes if node in NODE_SCORES}


HOME_SCORES = scores_for(home_tree())


def run_sync(generator):
    """Drive an effect generator without a runtime: run each Ask at once; its return value."""
    value = None
    try:
        while True:
            effect = generator.send(value)
            value = effect.call() if isinstance(effect, Ask) else None
    except StopIteration as stop:
        return stop.value
