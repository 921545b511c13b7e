"""Rule analyse_epipolar: not implemented yet (placeholder so the workflow graph is complete).

Running this rule fails loudly instead of writing fake outputs.
"""

raise NotImplementedError("workflow/scripts/analyse_epipolar.py is not implemented yet")
