"""The handover benchmark: named, versioned splits (:mod:`.splits`), a protocol of
ordered first-failure checks (:mod:`.protocol`), a runner that executes episodes as
independent tasks in-process or on Ray (:mod:`.runner`) and a static HTML report
(:mod:`.report`)."""
