"""app stage of drinklib."""
