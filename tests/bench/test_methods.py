"""The benchmark's methods: the flat-memory baseline is the engine configured as DESIGN.md
says (the whole flat memory shown to the VLM at once, no travel cost); the no-memory baseline
runs an episode with no memory at all."""

from tests.agent.search.conftest import run_sync
from tests.mocks.scripted_vlm import ScriptedVLM
from tests.mocks.trees import flat_tree

from heven.agent.search.pruning import prune
from heven.agent.search.traversal import Traversal
from heven.bench.episodes import generate_episodes
from heven.bench.methods import METHODS
from heven.bench.runner import run_episode
from heven.vlm import VLMConfig, make_vlm


def test_the_flat_memory_baseline_ranks_all_objects_in_one_call_and_ignores_distance():
    config = METHODS["flat-memory"].search
    assert not config.speculative  # it waits for the VLM before moving
    scores = {"pillow": 0.4, "lamp": 0.3, "pen": 0.2, "mug": 0.1}
    vlm = ScriptedVLM(scores=scores)
    pruned = run_sync(prune(flat_tree(), "find my wallet", vlm, config.k))
    assert len(vlm.calls) == 1 and len(pruned.kept["root"]) == 16  # the whole memory, once
    # distance grows with the score: the best is the farthest, yet it is visited first
    far = {leaf: 100.0 * pruned.scores[leaf] for leaf in pruned.kept["root"]}
    walk = Traversal(pruned, config, far.__getitem__, lambda node: 0.0)
    order, choice = [], walk.first()
    while choice is not None:
        order.append(choice.leaf)
        walk.visit(choice.leaf)
        choice = walk.next(choice.leaf)
    ranked = sorted(pruned.kept["root"], key=lambda leaf: (-pruned.scores[leaf], leaf))
    assert order[:4] == ranked[:4] and sorted(order) == sorted(ranked)


def test_the_no_memory_baseline_runs_an_episode_without_any_memory(two_rooms):
    method = METHODS["no-memory"]
    assert method.kind == "no-memory"
    episode = next(iter(generate_episodes([two_rooms], 1, seed=3)))
    run = run_episode(two_rooms, episode, method, None, make_vlm("offline", VLMConfig()), seed=3)
    row = run.row
    assert row["method"] == "no-memory" and row["episode"] == episode.id
    assert row["end_reason"] in ("stop", "gave_up", "step_limit"), row["reason"]
    assert row["vlm_calls"] >= 1  # the query was parsed by the VLM
    assert run.decisions[0]["kind"] in ("parse", "fallback")
    assert len(run.trajectory) > 1  # it moved, on the map it built itself
