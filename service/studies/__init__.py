"""The paper's studies (case studies, simulation study, user-study measures) as reproducible reports."""
