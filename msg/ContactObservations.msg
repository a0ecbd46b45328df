# The footsteps of one execution (published on /friction/contact_observations after each walk)
Header header
ContactObservation[] contacts
