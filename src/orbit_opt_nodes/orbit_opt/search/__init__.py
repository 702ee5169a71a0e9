"""Global search: DE/best/1/exp (paper 000 section 4.2) as a generation iterator (`de`)."""
