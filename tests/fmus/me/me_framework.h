/* The tests' Model Exchange framework, for the FMI version the build asks
 * for: -DFMI3 gives FMI 3.0 (fmi3_me.h), otherwise FMI 2.0 (fmi2_me.h).
 * A model file defines MODEL_GUID, N_REAL, N_INT, NX, NZ, STATE_VR, DER_VR
 * and NOMINAL, includes this, then defines start, compute, indicators and
 * event (see fmi2_me.h). */
#ifdef FMI3
#include "fmi3_me.h"
#else
#include "fmi2_me.h"
#endif
