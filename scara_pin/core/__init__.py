"""The ground floor: errors, input checks, files written whole, child processes, progress
lines and the report's document model (typed tables). Imports no other floor."""
