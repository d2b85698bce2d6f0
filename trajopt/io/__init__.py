"""The edges of trajopt: the task file (:mod:`.task`), the one output formatter
(:mod:`.output`), safe writes (:mod:`.files`), figures (:mod:`.plotting`, matplotlib loaded
lazily), ``results/`` (:mod:`.render`) and the command line (:mod:`.cli`)."""
