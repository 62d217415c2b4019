"""synth stage of drinklib."""
