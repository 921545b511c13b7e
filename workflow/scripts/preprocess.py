"""Rule preprocess: not implemented yet (placeholder so the workflow graph is complete).

Running this rule fails loudly instead of writing fake outputs.
"""

raise NotImplementedError("workflow/scripts/preprocess.py is not implemented yet")
