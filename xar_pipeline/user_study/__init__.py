"""A user study people take in a browser, from a finished run of the key/door study
(§IV of Sakai et al. 2023): ``xar study RUN --out STUDY`` prepares it
(:mod:`~xar_pipeline.user_study.prepare`: the schedule of :mod:`~.design`, the questions of
:mod:`~.questionnaire`), ``xar serve STUDY`` runs it (:mod:`~.server`, the pages of
:mod:`~.pages`; the answers in SQLite, :mod:`~.store`; who is where, :mod:`~.study`), and
``xar study export STUDY`` writes the answers file ``xar analyze`` reads.
"""
