# no fields at all
