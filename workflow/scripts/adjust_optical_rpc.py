"""Rule adjust_optical_rpc: not implemented yet (placeholder so the workflow graph is complete).

Running this rule fails loudly instead of writing fake outputs.
"""

raise NotImplementedError("workflow/scripts/adjust_optical_rpc.py is not implemented yet")
