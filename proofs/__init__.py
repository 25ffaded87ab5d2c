"""Z3 encodings of the resolvers' rules and the proofs built on them."""
