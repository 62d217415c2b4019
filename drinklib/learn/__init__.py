"""learn stage of drinklib."""
