"""controller layer of the DECISION navigation stack (see DESIGN.md section 2)."""
