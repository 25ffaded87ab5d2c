"""Give way by hovering: an example resolver plug-in for aam-verify (docs/plugins.md, SPEC §12).

Aircraft decide one by one in priority order.  Each flies its nominal move unless that move
would meet a move already decided by a higher-priority aircraft (same target vertex, or the
two swap); then it hovers on its vertex for the step.  No built-in resolver hovers.
"""

__all__ = ["GiveWayByHovering"]


class GiveWayByHovering:
    """Fly nominal; hover when a higher-priority aircraft's decided move is in the way."""

    def decide(self, view):
        answer = {}
        claimed = []  # (from, to) of the moves already decided, higher priority first
        for a in view.aircraft:
            target = view.lattice.step(a.position, view.nominal(a.index))
            blocked = any(target == to or (target == frm and to == a.position) for frm, to in claimed)
            if blocked:
                answer[a.index] = "hold"
                claimed.append((a.position, a.position))
            else:
                answer[a.index] = view.nominal(a.index)
                claimed.append((a.position, target))
        return answer
