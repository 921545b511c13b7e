"""Rule validate_s2p_pair: not implemented yet (placeholder so the workflow graph is complete).

Running this rule fails loudly instead of writing fake outputs.
"""

raise NotImplementedError("workflow/scripts/validate_s2p_pair.py is not implemented yet")
