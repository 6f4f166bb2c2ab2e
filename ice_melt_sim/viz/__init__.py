"""Visual logging (rerun)."""
