# placeholder (being written)
name: occupancy
