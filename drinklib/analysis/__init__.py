"""analysis stage of drinklib."""
