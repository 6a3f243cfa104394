"""A planner that runs a fixed script of runtime effects (for runtime tests)."""

from heven.agent.runtime.effects import PlanResult


class ScriptPlanner:
    """Runs a fixed script of effects and records what each resumed with, and when."""

    def __init__(self, clock, script):
        self.clock, self.script, self.log = clock, script, []

    def run(self):
        for effect in self.script:
            value = yield effect
            self.log.append((type(effect).__name__, self.clock.now(), value))
        return PlanResult("stop", "script done")

    def watch(self, observation):
        return ()

    def interrupts(self, ask, answer):
        return False
