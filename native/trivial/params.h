/* Trivial parameters: the C image of benchmarks/trivial/Trivial.py TABLE (same names,
 * same order; double for real, int for integer entries). */
#ifndef TRIVIAL_PARAMS_H
#define TRIVIAL_PARAMS_H

typedef struct {
    int load_mode;   /* 1  mirrors SpEhsa's switch (no effect) */
    double gain;     /* N/m  unused */
    double h_max;    /* s  unused */
} TrivialParams;

#endif /* TRIVIAL_PARAMS_H */
