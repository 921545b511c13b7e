"""Rule validate_sar_rpc: not implemented yet (placeholder so the workflow graph is complete).

Running this rule fails loudly instead of writing fake outputs.
"""

raise NotImplementedError("workflow/scripts/validate_sar_rpc.py is not implemented yet")
