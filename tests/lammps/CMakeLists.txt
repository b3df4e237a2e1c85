# LAMMPS adapter tests (see README)
