"""prep stage of drinklib."""
