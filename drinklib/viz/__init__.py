"""viz stage of drinklib."""
