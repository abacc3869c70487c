"""What a run measures of its flow: heat transfer and rolls of convection, and the drop's motion."""
