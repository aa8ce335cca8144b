"""The application layer of hybrid8: the command line and the tools built on the generated code
(trajectory inverse dynamics, the paper's example). Nothing in the derivations imports it."""
