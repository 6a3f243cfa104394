"""Shared fixtures of the search tests: the hand-made home's scripted VLM scores."""

from heven.agent.runtime.effects import Ask

# Scores by candidate text (normalised over the offered candidates by the ScriptedVLM).
HOME_SCORES = {
    "bedroom": 0.5,
    "living room": 0.3,
    "kitchen": 0.2,
    "bedside": 0.6,
    "study": 0.4,
    "lounge": 1.0,
    "cooking": 1.0,
    "nightstand: lamp": 0.6,
    "bed: pillow": 0.3,
    "chair: towel": 0.1,
    "desk: pen": 0.6,
    "shelf: vase": 0.4,
    "sofa: cushion": 0.55,
    "tv stand: remote control": 0.45,
    "counter: mug": 1.0,
}


def run_sync(generator):
    """Drive an effect generator without a runtime: run each Ask at once; its return value."""
    value = None
    try:
        while True:
            effect = generator.send(value)
            value = effect.call() if isinstance(effect, Ask) else None
    except StopIteration as stop:
        return stop.value
