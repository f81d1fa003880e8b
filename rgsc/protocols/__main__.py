"""``python -m rgsc.protocols``: recompute the committed feasibility table
(:data:`rgsc.protocols.FEASIBILITY_CSV`) and print the feasible T it gives per engine."""

from rgsc.protocols.feasible import feasible_T, write_feasibility
from rgsc.protocols.variants import GYM, PYMUNK

if __name__ == "__main__":  # pragma: no cover
    write_feasibility()
    for env in (GYM, PYMUNK):
        print(env, feasible_T(env))
