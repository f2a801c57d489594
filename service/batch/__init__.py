"""Many requests, and the studies' conditions, on local worker processes or a Ray cluster: `engine` (where tasks
run), `files` (a batch's requests and its resumable results), `runner` (`handover batch`)."""
