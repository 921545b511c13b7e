"""Rule plot_evaluation: not implemented yet (placeholder so the workflow graph is complete).

Running this rule fails loudly instead of writing fake outputs.
"""

raise NotImplementedError("workflow/scripts/plot_evaluation.py is not implemented yet")
