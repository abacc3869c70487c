"""A case file read, validated and derived into the numbers a run uses."""
